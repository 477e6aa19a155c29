"""run_demo: the project's main job on its own default data (what `make demo` runs).

Synthesizes the default orchard, builds the canopy map of the first snapshot (the map image),
and casts one virtual canopy scan on the second snapshot (the tracking image) at an aisle point,
drawn as a picture.
"""
import argparse
import os
import sys
import time

import cv2
import numpy as np

from canopy_mcl import _core
from canopy_mcl.drawing import draw_scan
from canopy_mcl.synthetic import DatasetRequest, write_dataset


def main(argv=None):
    p = argparse.ArgumentParser(prog="run_demo", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="output/demo", help="output folder")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    out = os.path.abspath(args.out)

    print("== 1/3 synthetic orchard ==")
    orchard_dir = os.path.join(out, "orchard")
    t0 = time.perf_counter()
    gt = write_dataset(DatasetRequest(out_dir=orchard_dir, seed=args.seed, snapshots=4))
    res = gt["resolution"]
    print(f"written to {orchard_dir} in {time.perf_counter() - t0:.1f} s "
          f"({len(gt['snapshots'])} snapshots, {gt['orchard']['trees']} trees, "
          f"ground_truth.yaml, overview.png)")

    print("== 2/3 canopy map of the map image (snapshot_00) ==")
    snap0 = gt["snapshots"][0]
    img0 = cv2.imread(os.path.join(orchard_dir, snap0["image"]))
    extraction = _core.extract_canopies(img0, res)
    truth = cv2.imread(os.path.join(orchard_dir, snap0["canopy_mask"]), cv2.IMREAD_GRAYSCALE) > 0
    mask = extraction["mask"] > 0
    iou = np.count_nonzero(mask & truth) / max(1, np.count_nonzero(mask | truth))
    prefix = os.path.join(out, "map", "canopy_map")
    os.makedirs(os.path.dirname(prefix), exist_ok=True)
    built = _core.build_canopy_map(extraction["mask"], res, prefix)
    print(f"{built['canopies']} canopies (IoU {iou:.3f} with the ground-truth mask) -> "
          f"{prefix}.yaml, {prefix}.pgm")

    print("== 3/3 one virtual canopy scan on the tracking image (snapshot_01) ==")
    snap1 = gt["snapshots"][1]
    img1 = cv2.imread(os.path.join(orchard_dir, snap1["image"]))
    mask1 = _core.extract_canopies(img1, res)["mask"]
    # an aisle point: between the middle trees of the two middle rows
    trees = {t["label"]: t for t in gt["trees"]}
    rows, per_row = gt["orchard"]["rows"], gt["orchard"]["trees_per_row"]
    spots = []
    for t in gt["trees"]:
        if t["row"] == rows // 2 - 1 and not t["young"]:
            up = [u for u in gt["trees"] if u["row"] == t["row"] + 1 and u["index"] == t["index"]]
            if up:
                spots.append(((t["x"] + up[0]["x"]) / 2, (t["y"] + up[0]["y"]) / 2, abs(t["index"] - per_row // 2)))
    x, y, _ = min(spots, key=lambda s: s[2])
    a = np.array(snap1["world_to_pixel"])
    u, v = a[:, :2] @ [x, y] + a[:, 2] - 0.5  # pixel centres at integers for the scanner
    scan = _core.virtual_scan(mask1, float(u), float(v), res)
    picture = draw_scan(img1, scan, (u, v), res)
    half = int(scan["range_max"] / res) + 40
    crop = picture[max(0, int(v) - half):int(v) + half, max(0, int(u) - half):int(u) + half]
    scan_png = os.path.join(out, "virtual_scan.png")
    cv2.imwrite(scan_png, crop)
    finite = np.isfinite(scan["ranges"])
    print(f"scan at world ({x:.2f}, {y:.2f}) m: {scan['valid_beams']} of {len(scan['ranges'])} "
          f"beams hit a canopy, nearest {np.min(scan['ranges'][finite]):.2f} m -> {scan_png}")
    print(f"\ndemo done: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
