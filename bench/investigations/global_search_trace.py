#!/usr/bin/env python3
"""One global search, update by update (why a search finds the robot or not): the
weight held within 1 m and 0.2 rad of the truth, the heaviest cluster's weight, the estimate's
error, the scan's valid beams, and the updates at which the search drew particles from the scan
(its start and its reseeds, UpdateReport.seeded). Runs the canopies of one experiment of a
finished campaign (its prepared scene) and writes a PNG.

    bench/investigations/global_search_trace.py CAMPAIGN_DIR [--pair plot_a_0-2] [--trajectory narrow_passage]
                                 [--seed 5] [--heading full] [--out PNG]

The default is the start of docs/localization.md's diagnosis: its first scan sees 5 beams.
"""
import argparse
import os
import sys

import numpy as np

from canopy_mcl import _core
from canopy_mcl.campaigns import runner
from canopy_mcl.localization import parameters, simulation

HERE = os.path.dirname(os.path.abspath(__file__))


def trace(scene, trajectory, params, seed):
    loc = simulation.localizer(scene.maps["canopies"], scene.resolution, params, seed=seed)
    mask, res, rows_px = scene.scan_masks["canopies"], scene.resolution, scene.shape[0]
    out = []
    for k, p in enumerate(trajectory.poses):
        s = _core.virtual_scan(mask, p[0] / res - 0.5, rows_px - p[1] / res - 0.5, res, valid=scene.scan_valid)
        r = loc.update(tuple(p), s["ranges"], s["angle_min"], s["angle_increment"], s["range_max"])
        if not r.updated:
            continue
        P, W = loc.particles(), loc.weights()
        near = (np.hypot(P[:, 0] - p[0], P[:, 1] - p[1]) < 1.0) & (np.abs(np.angle(np.exp(1j * (P[:, 2] - p[2])))) < 0.2)
        e = loc.estimate()
        out.append((k / trajectory.rate, W[near].sum(), e.cluster_weight, np.hypot(e.x - p[0], e.y - p[1]),
                    r.valid_beams, r.seeded))
    return np.array(out, float)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("campaign_dir")
    p.add_argument("--pair", default="plot_a_0-2")
    p.add_argument("--trajectory", default="narrow_passage")
    p.add_argument("--seed", type=int, default=5)
    p.add_argument("--heading", choices=["narrow", "full"], default="full")
    p.add_argument("--seconds", type=float, default=25.0, help="how much of the run to plot")
    p.add_argument("--out", default=os.path.join(HERE, "..", "..", "docs", "images", "global_search_climbed.png"))
    args = p.parse_args(argv)
    folder = runner.scene_dir(args.campaign_dir, args.pair)
    if not os.path.isfile(os.path.join(folder, "scene.npz")):
        print(f"global_search_trace: no prepared scene at {folder} (run the campaign first)", file=sys.stderr)
        return 2
    scene, trajectories = runner.load_prepared(args.pair, folder)
    if args.trajectory not in trajectories:
        print(f"global_search_trace: no trajectory '{args.trajectory}' in {folder}", file=sys.stderr)
        return 2
    t = trace(scene, trajectories[args.trajectory], parameters.heading(args.heading), args.seed)
    t = t[t[:, 0] <= args.seconds]
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    a1.plot(t[:, 0], t[:, 1], color="tab:green", label="weight within 1 m and 0.2 rad of the truth")
    a1.plot(t[:, 0], t[:, 2], color="tab:red", label="heaviest cluster's weight (the estimate's)")
    for x in t[t[:, 5] > 0, 0]:
        a1.axvline(x, color="grey", lw=0.8, ls=":")
    a1.set_ylabel("share of the weight")
    a1.legend(fontsize=7, loc="center right")
    a1.set_title(f"{args.pair} {args.trajectory.replace('_', ' ')}, seed {args.seed}, heading {args.heading}: "
                 "dotted, the updates that seeded from the scan", fontsize=8)
    a2.semilogy(t[:, 0], np.maximum(t[:, 3], 1e-3), color="black", label="estimate error (m)")
    a2.axhline(1.0, color="grey", lw=0.8, ls=":")
    b = a2.twinx()
    b.step(t[:, 0], t[:, 4], color="tab:blue", where="post", lw=0.8)
    b.set_ylabel("valid beams", color="tab:blue")
    a2.set_ylabel("estimate error (m)")
    a2.set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    seeds = t[t[:, 5] > 0]
    print(f"seeded at {', '.join(f'{x:.1f} s ({int(n)} beams)' for x, n in seeds[:, [0, 4]])}; "
          f"first within 1 m: {next((f'{x:.1f} s' for x, e in t[:, [0, 3]] if e < 1.0), 'never')}; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
