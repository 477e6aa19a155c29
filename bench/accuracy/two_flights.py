#!/usr/bin/python3
"""One map from two flights: the canopy-mask IoU between a map image's extraction and that of
the same ground in a later flight, before (the image's own colours, no chroma guide) and after
(the defaults, extracted as the map image was: canopy_mcl.perception.two_flights).

    python3 bench/accuracy/two_flights.py OUT [--images all|NAME,NAME,...] [--snapshots 6]

Real: every image of ../shared/data/real against its other-light twin (evaluation.other_light),
taken as aligned. Synthetic: the default orchard's snapshots (other hours and seasons) registered
onto the first. Writes OUT/two_flights.md and OUT/two_flights.png."""
import argparse
import glob
import os
import sys

import cv2
import numpy as np

REAL = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "shared", "data", "real")
BEFORE = {"chroma_guide_px": 0.0}


def ious(map_bgr, map_valid, later_bgr, later_valid, resolution, registration):
    """(before, after, calibration) canopy IoUs over the images' common valid area."""
    from canopy_mcl import _core
    from canopy_mcl.perception.evaluation import mask_iou
    from canopy_mcl.perception.two_flights import align, extract_like_map
    aligned = align(map_bgr, later_bgr, later_valid, registration)
    old_map = _core.extract_canopies(map_bgr, resolution, valid=map_valid, options=BEFORE)
    old = _core.extract_canopies(aligned.image, resolution, valid=aligned.valid, options=BEFORE,
                                 soil_hue="on" if old_map.soil_hue_used else "off")
    new_map = _core.extract_canopies(map_bgr, resolution, valid=map_valid)
    new, calibration = extract_like_map(new_map, map_bgr, aligned, resolution)
    both = (aligned.valid > 0) & (new_map.valid > 0)
    return (mask_iou(old_map.mask * both, old.mask * both), mask_iou(new_map.mask * both, new.mask * both),
            calibration)


def real_rows(names):
    from canopy_mcl.perception.evaluation import other_light
    from canopy_mcl.perception.imagery import read_top_view
    for name in names:
        view = read_top_view(os.path.join(REAL, f"{name}.tif"))
        yield (name,) + ious(view.bgr, view.valid, other_light(view.bgr, view.valid), view.valid, view.resolution, "none")


def synthetic_rows(folder, snapshots):
    from canopy_mcl.synthetic import DatasetRequest, write_dataset
    gt = write_dataset(DatasetRequest(out_dir=folder, seed=1, snapshots=snapshots), progress=lambda _: None)
    first = cv2.imread(os.path.join(folder, gt["snapshots"][0]["image"]))
    for s in gt["snapshots"][1:]:
        later = cv2.imread(os.path.join(folder, s["image"]))
        name = f"synthetic {s['name']} ({s['season']}, {s['hour']:.1f} h)"
        yield (name,) + ious(first, None, later, None, gt["resolution"], "auto")


def write_outputs(out, rows):
    lines = ["| image | IoU before | IoU after | colours |", "| --- | --- | --- | --- |"]
    lines += [f"| {n} | {b:.3f} | {a:.3f} | {'matched' if c.colours_matched else 'own'} |" for n, b, a, c in rows]
    real = np.array([(b, a) for n, b, a, _ in rows if not n.startswith("synthetic")]).reshape(-1, 2)
    if len(real):
        lines.append(f"| **real, {len(real)} images: min / mean / under 0.93** | {real[:, 0].min():.3f} / "
                     f"{real[:, 0].mean():.3f} / {(real[:, 0] < 0.93).sum()} | {real[:, 1].min():.3f} / "
                     f"{real[:, 1].mean():.3f} / {(real[:, 1] < 0.93).sum()} | |")
    with open(os.path.join(out, "two_flights.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(10, 4))
    x = np.arange(len(rows))
    ax.bar(x - 0.2, [r[1] for r in rows], 0.4, label="before")
    ax.bar(x + 0.2, [r[2] for r in rows], 0.4, label="after")
    ax.axhline(0.93, color="k", lw=0.8, ls="--")
    ax.set_xticks(x, [r[0].replace("olive_puglia_", "").replace("synthetic ", "s:")[:14] for r in rows],
                  rotation=90, fontsize=7)
    ax.set_ylim(0.5, 1.0)
    ax.set_ylabel("canopy IoU, map vs later flight")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "two_flights.png"), dpi=120)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out")
    p.add_argument("--images", default="all", help="all, none, or NAME,NAME (of ../shared/data/real, no .tif)")
    p.add_argument("--snapshots", type=int, default=6, help="synthetic snapshots (0: none)")
    args = p.parse_args()
    os.makedirs(args.out, exist_ok=True)
    if args.images == "all":
        names = sorted(os.path.basename(f)[:-4] for f in glob.glob(os.path.join(REAL, "*.tif")))
    else:
        names = [] if args.images == "none" else args.images.split(",")
    rows = []
    for row in real_rows(names):
        rows.append(row)
        print(f"{row[0]}: {row[1]:.3f} -> {row[2]:.3f} ({row[3]})", flush=True)
    if args.snapshots > 1:
        for row in synthetic_rows(os.path.join(args.out, "synthetic"), args.snapshots):
            rows.append(row)
            print(f"{row[0]}: {row[1]:.3f} -> {row[2]:.3f} ({row[3]})", flush=True)
    write_outputs(args.out, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
