#!/usr/bin/env python3
"""Why a full-heading global start fails with amcl's start and not with the scan-seeded one:
one seed of the amcl comparison protocol (bench/amcl_protocol.py) on the real CearLab canopy
map, heading +-pi, run with global_candidates_per_bin 0 (amcl's start: max_particles uniform
poses) and with the default. Per filter update: the weight held within 1 m and 0.2 rad of the
truth, the weight of the heaviest cluster elsewhere, and the particle count. Writes the plot
(default docs/images/global_start.png) and prints the counts at the first update.

    bench/investigations/global_start_diagnosis.py [--seed 15] [--out PNG]
"""
import argparse
import os
import sys

import cv2
import numpy as np

from canopy_mcl.experiments import map_drive
from canopy_mcl.localization import parameters, simulation

HERE = os.path.dirname(os.path.abspath(__file__))
CEARLAB = os.path.join(HERE, "..", "..", "..", "shared", "data", "real", "cearlab_maps", "map_canopies.pgm")


def trace(image, drive, params, seed):
    loc = simulation.localizer(image, 0.05, params, seed=seed)
    rows = []
    for i, p in enumerate(drive.poses):
        r = loc.update(tuple(p), drive.ranges[i], drive.angle_min, drive.angle_increment, drive.range_max)
        if not r.updated:
            continue
        P, W = loc.particles(), loc.weights()
        at = (np.hypot(P[:, 0] - p[0], P[:, 1] - p[1]) < 1.0) & (np.abs(np.angle(np.exp(1j * (P[:, 2] - p[2])))) < 0.2)
        e = loc.estimate()
        wrong = np.hypot(e.x - p[0], e.y - p[1]) > 1.0
        rows.append((drive.times[i], W[at].sum(), e.cluster_weight if wrong else 0.0, len(P), int(at.sum())))
    return np.array(rows)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seed", type=int, default=15, help="a seed whose amcl-style start fails (15, 17, 20)")
    p.add_argument("--out", default=os.path.join(HERE, "..", "..", "docs", "images", "global_start.png"))
    args = p.parse_args(argv)
    if not os.path.isfile(CEARLAB):
        print(f"skipped: no CearLab map at {CEARLAB}")
        return 0
    image = cv2.imread(CEARLAB, cv2.IMREAD_UNCHANGED)
    drive = map_drive.column_drive(image, 0.05)
    full = parameters.heading("full")
    default_k = parameters.defaults()["global_candidates_per_bin"]
    cases = [("amcl's start (global_candidates_per_bin 0)", {**full, "global_candidates_per_bin": 0}),
             (f"scan-seeded start (global_candidates_per_bin {default_k:g}, the default)", full)]
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), sharey=True)
    for ax, (name, params) in zip(axes, cases):
        t = trace(image, drive, params, args.seed)
        print(f"{name}: after the first update {int(t[0, 4])} of {int(t[0, 3])} particles within 1 m and 0.2 rad "
              f"of the truth; at the end {t[-1, 1]:.2f} of the weight there")
        ax.plot(t[:, 0], t[:, 1], label="weight at the truth (1 m, 0.2 rad)")
        ax.plot(t[:, 0], t[:, 2], label="heaviest cluster elsewhere (when it is the estimate)")
        ax.plot(t[:, 0], t[:, 3] / 20000, ":", color="grey", label="particles / 20000")
        ax.set_title(f"{name}\nCearLab map, heading +-pi, seed {args.seed}", fontsize=9)
        ax.set_xlabel("time (s)")
    axes[0].set_ylabel("share")
    axes[0].legend(fontsize=8, loc="center right")
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
