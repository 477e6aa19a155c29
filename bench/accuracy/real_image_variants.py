#!/usr/bin/env python3
"""The shared real parcels as other imagery would show them (the imagery users bring), end
to end through run_experiment as a user runs it (auto registration, defaults), canopies, N
repetitions of one trajectory each:

- rotated: the parcel turned in a larger raster with white fill, tracked in the same image under
  other light applied to the whole raster, fill and all (the fill turns beige);
- strip: a band three rows wide cut along the rows, tracked under other light;
- coarse: averaged down to 0.3 m/px with black fill, tracked under other light;
- cool / dark: tracked under a cooler, brighter light (exposure 1.2, white balance -10 %, blur 1
  px, JPEG 50) or a darker, warmer one (0.6, +15 %, 1 px, JPEG 50);
- rgba: the rotated parcel as a PNG whose fill is transparent (alpha 0) over green pixels;
- left / bottom: the parcel's left or bottom three fifths as a parcel of its own (white fill,
  no georeference), tracked under other light: parcels the tools have not seen, of the same
  imagery.

Prints a Markdown table (variant, image, trajectory, convergence, in-band rate, error after
settling) and writes it with each experiment's results under OUT.

    python3 bench/accuracy/real_image_variants.py OUT [--repetitions 3] [--trajectory narrow_passage|all]
        [--variants rotated,strip,...] [--images olive_puglia_229,...|all]
"""
import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REAL = os.path.join(HERE, "..", "..", "..", "shared", "data", "real")
RUN_EXPERIMENT = os.path.join(HERE, "..", "..", "scripts", "run_experiment")


VARIANTS = ("rotated", "strip", "coarse", "cool", "dark", "rgba", "left", "bottom")


def variants(name, view, wanted=VARIANTS):
    """(variant, map image, tracking image, resolution or None to read it from the file), of
    those in `wanted`."""
    from canopy_mcl.perception.evaluation import other_light, rotated_in_fill as rotated
    white = view.bgr.copy()
    white[view.valid == 0] = 255
    turned = rotated(white, 12) if {"rotated", "rgba"} & set(wanted) else None
    if "rotated" in wanted:
        yield "rotated", turned, other_light(turned), view.resolution
    if "strip" in wanted:
        yield strip(view, white)
    if "coarse" in wanted:
        black = view.bgr.copy()
        black[view.valid == 0] = 0
        coarse = cv2.resize(black, None, fx=view.resolution / 0.3, fy=view.resolution / 0.3, interpolation=cv2.INTER_AREA)
        yield "coarse 0.3 m/px", coarse, other_light(coarse, (coarse.max(axis=2) > 5).astype(np.uint8) * 255), 0.3
    if "cool" in wanted:
        yield "cool", None, other_light(view.bgr, view.valid, 1.2, -0.1, 1.0, 50), None
    if "dark" in wanted:
        yield "dark", None, other_light(view.bgr, view.valid, 0.6, 0.15, 1.0, 50), None
    if "rgba" in wanted:
        rgba = np.dstack([turned, np.where(turned.min(axis=2) >= 250, 0, 255).astype(np.uint8)])
        rgba[rgba[..., 3] == 0, :3] = (40, 90, 40)
        yield "rgba", rgba, other_light(turned), view.resolution
    h, w = white.shape[:2]
    for part, crop in (("left", white[:, : w * 3 // 5]), ("bottom", white[h * 2 // 5:])):
        if part in wanted:
            crop = np.ascontiguousarray(crop)
            yield part, crop, other_light(crop, (crop.min(axis=2) < 250).astype(np.uint8) * 255), view.resolution


def strip(view, white):
    """A band three row spacings wide cut along the rows (turned onto the image's x axis)."""
    from canopy_mcl.perception.evaluation import other_light, rotated_in_fill as rotated
    from canopy_mcl.perception.geometry import find_rows
    from canopy_mcl import _core
    from canopy_mcl.frames import pixel_to_world
    from canopy_mcl.experiments.scene import tree_positions
    ex = _core.extract_canopies(view.bgr, view.resolution, valid=view.valid)
    g = find_rows(pixel_to_world(tree_positions(ex), view.resolution, view.bgr.shape[0]))
    level = rotated(white, -np.degrees(np.arctan2(g.direction[1], g.direction[0])))
    band = int(round(3 * g.row_spacing / view.resolution))
    band_px = level[level.shape[0] // 2 - band // 2: level.shape[0] // 2 + band // 2].copy()
    return "strip", band_px, other_light(band_px, (band_px.min(axis=2) < 250).astype(np.uint8) * 255), view.resolution


def run_one(map_image, tracking_image, resolution, trajectory, repetitions, out):
    """One run_experiment, canopies; the table's last three cells (or the refusal)."""
    cmd = ["/usr/bin/python3", RUN_EXPERIMENT, "--map-image", map_image, "--tracking-image", tracking_image,
           "--trajectory", trajectory, "--instance", "canopies", "--repetitions", str(repetitions),
           "--out", out, "--overwrite"]
    if resolution is not None:
        cmd += ["--resolution", str(resolution)]
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode != 0:   # refused, or killed (no message): the table goes on
        return f"refused: {(run.stderr.strip().splitlines() or [f'exit status {run.returncode}'])[-1]} | | |"
    try:
        with open(os.path.join(out, "metrics.json")) as f:
            m = json.load(f)["canopies"]
    except (OSError, ValueError, KeyError) as e:
        return f"no metrics: {e} | | |"
    error = m["error_after_settling"]
    return (f"{round(m['convergence_rate'] * m['repetitions'])}/{m['repetitions']} | "
            f"{m['in_band_rate']:.3f} | {'-' if error is None else f'{error:.3f}'} |")


def main(argv=None):
    from canopy_mcl.perception.imagery import read_top_view
    from real_image_experiments import write_table   # beside this script
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out")
    p.add_argument("--repetitions", type=int, default=3)
    p.add_argument("--jobs", type=int, default=1, help="experiments at a time")
    p.add_argument("--trajectory", default="narrow_passage", help="a named trajectory, or 'all'")
    p.add_argument("--variants", default="rotated,strip,coarse,cool,dark,rgba",
                   help="comma-separated, of: rotated, strip, coarse, cool, dark, rgba, left, bottom")
    p.add_argument("--images", default="olive_puglia_229,olive_puglia_6,olive_puglia_156,geosam2_google_small_orchard",
                   help="comma-separated names of the shared real images, or 'all'")
    args = p.parse_args(argv)
    if not os.path.isdir(REAL):
        print(f"no real data at {REAL}", file=sys.stderr)
        return 2
    from canopy_mcl.experiments.trajectories import TRAJECTORIES
    trajectories = TRAJECTORIES if args.trajectory == "all" else [t.strip() for t in args.trajectory.split(",")]
    wanted = {v.strip() for v in args.variants.split(",")}
    images = sorted(os.path.splitext(f)[0] for f in os.listdir(REAL) if f.endswith(".tif"))
    names = images if args.images == "all" else [n.strip() for n in args.images.split(",")]
    for what, given, known in (("trajectory", trajectories, TRAJECTORIES), ("variant", wanted, VARIANTS),
                               ("image", names, images)):
        unknown = sorted(set(given) - set(known))
        if unknown:
            print(f"unknown {what} {', '.join(unknown)} (known: {', '.join(known)})", file=sys.stderr)
            return 2
    jobs = []   # (first cells, run_one's arguments)
    rows = ["| variant | image | trajectory | converged | in-band rate | error after settling m |",
            "| --- | --- | --- | --- | --- | --- |"]
    for name in names:
        source = os.path.join(REAL, name + ".tif")
        view = read_top_view(source)
        for variant, map_bgr, tracking, resolution in variants(name, view, wanted):
            folder = os.path.join(args.out, name, variant.split()[0])
            os.makedirs(folder, exist_ok=True)
            map_image = source
            if map_bgr is not None:
                map_image = os.path.join(folder, "map.png")
                cv2.imwrite(map_image, map_bgr)
            tracking_image = os.path.join(folder, "tracking.jpg")
            cv2.imwrite(tracking_image, tracking, [cv2.IMWRITE_JPEG_QUALITY, 95])
            for trajectory in trajectories:
                jobs.append((f"| {variant} | {name} | {trajectory} | ",
                             (map_image, tracking_image, resolution, trajectory, args.repetitions,
                              os.path.join(folder, "experiment" if len(trajectories) == 1 else trajectory))))
    with ThreadPoolExecutor(args.jobs) as pool:   # each experiment is a process of its own
        for (cells, _), result in zip(jobs, pool.map(lambda job: run_one(*job[1]), jobs)):
            rows.append(cells + result)
            print(rows[-1], flush=True)
    write_table(args.out, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
