#!/usr/bin/env python3
"""Benchmark: synthesizing a 100 m x 100 m orchard block at 0.026 m/px (target: <= 10 s).

Reports medians over repeated runs in this process, and the ratio to a baseline measured in the
same process: the I/O floor, i.e. encoding one image of the same size as JPEG plus its mask as
PNG, which any generator writing these files must pay.
"""
import os
import statistics
import sys
import tempfile
import time

import cv2

from canopy_mcl.synthetic import DatasetRequest, OrchardSpec, write_dataset

REPEATS = 3
# 11 rows x 13 trees with the default headland: a world of about 101.9 m x 101.7 m.
SPEC = dict(rows=11, trees_per_row=13, row_angle_deg=0.0)


def median_seconds(fn, repeats=REPEATS):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times


def main():
    with tempfile.TemporaryDirectory() as tmp:
        results = {}
        gt = None
        for k in (1, 4):
            def run(k=k):
                nonlocal gt
                gt = write_dataset(DatasetRequest(out_dir=os.path.join(tmp, f"k{k}"), seed=1,
                                                  snapshots=k, spec=OrchardSpec(**SPEC)),
                                   progress=lambda s: None)
            results[k] = median_seconds(run)
        w, h = gt["snapshots"][0]["size_px"]
        img = cv2.imread(os.path.join(tmp, "k4", gt["snapshots"][0]["image"]))
        mask = cv2.imread(os.path.join(tmp, "k4", gt["snapshots"][0]["canopy_mask"]), 0)

        def io_floor():
            cv2.imwrite(os.path.join(tmp, "floor.jpg"), img, [cv2.IMWRITE_JPEG_QUALITY, 92])
            cv2.imwrite(os.path.join(tmp, "floor.png"), mask, [cv2.IMWRITE_PNG_COMPRESSION, 1])
        floor, _ = median_seconds(io_floor, 5)

    print(f"synthesis benchmark: {gt['extent_m'][0]:.1f} x {gt['extent_m'][1]:.1f} m, "
          f"{w} x {h} px at {gt['resolution']} m/px, {len(gt['trees'])} trees, "
          f"{os.cpu_count()} cores, median of {REPEATS}")
    print(f"  baseline (same process): I/O floor, one JPEG + one PNG of this size: {floor:.3f} s")
    for k, (med, times) in results.items():
        print(f"  {k} snapshot{'s' if k > 1 else ' '}: median {med:5.2f} s "
              f"({med / k:4.2f} s per snapshot, {med / (k * floor):4.1f} x the I/O floor per "
              f"snapshot; runs {', '.join(f'{t:.2f}' for t in times)})")
    target = 10.0
    verdict = "meets" if results[4][0] <= target else "MISSES"
    print(f"  target: <= {target:.0f} s for the block: {verdict} it with the default 4 snapshots "
          f"({results[4][0]:.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
