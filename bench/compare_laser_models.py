#!/usr/bin/python3
"""Which laser model converges better on the synthetic orchard? (The default's justification.)

The demo's setting: map from snapshot_00, scans from snapshot_01 (registered with the ground
truth), global start, the middle aisle at 1 m/s; both models with the paper's parameters, the
same seeds. Prints convergence, settling time and error for each model.
"""
import os
import sys
import tempfile
import time

import cv2
import numpy as np

from canopy_mcl import _core
from canopy_mcl.experiments.metrics import first_in_band
from canopy_mcl.localization.simulation import run
from canopy_mcl.synthetic import DatasetRequest, aisle_poses, write_dataset

SEEDS = range(1, 6)


def main():
    with tempfile.TemporaryDirectory() as tmp:
        gt = write_dataset(DatasetRequest(out_dir=tmp, seed=1, snapshots=2), progress=lambda s: None)
        res = gt["resolution"]
        s0, s1 = gt["snapshots"]
        map_image = _core.build_canopy_map(
            _core.extract_canopies(cv2.imread(os.path.join(tmp, s0["image"])), res).mask, res)["image"]
        w, h = s0["size_px"]
        aligned = cv2.warpAffine(cv2.imread(os.path.join(tmp, s1["image"])), np.array(s1["to_first"]), (w, h))
        scan_mask = _core.extract_canopies(aligned, res).mask
    poses = aisle_poses(gt)
    print(f"laser models on the synthetic orchard: {len(poses) / 30:.0f} s aisle drive, global start, "
          f"seeds {SEEDS.start}-{SEEDS.stop - 1}")
    for model in ("likelihood_field", "mrpt_likelihood_field"):
        settle, after, final, wall = [], [], [], 0.0
        for seed in SEEDS:
            t0 = time.perf_counter()
            result = run(map_image, scan_mask, res, poses, params={"laser_model_type": model}, seed=seed)
            wall += time.perf_counter() - t0
            t, err = result.errors()
            s = first_in_band(t, err)
            settle.append(s)
            final.append(err[-1])
            if s is not None:
                after.append(np.nanmean(err[t >= s]))
        conv = [s for s in settle if s is not None]
        print(f"  {model:<22} converged {len(conv)}/{len(settle)}, settling "
              f"{np.mean(conv) if conv else float('nan'):5.1f} s, mean error after settling "
              f"{np.mean(after) if after else float('nan'):.3f} m, final error median "
              f"{np.median(final):.3f} m, {wall / len(settle):.1f} s per run")
    return 0


if __name__ == "__main__":
    sys.exit(main())
