#!/usr/bin/env python3
"""The protocol on which canopy_mcl was compared with ROS amcl (docs/localization.md), on the
real CearLab canopy map: a drive down the map's freest column, 360-beam scans cast on the map
image, exact odometry, global localization, the paper's parameters.

Runs the narrow heading (the paper's +-0.087 rad) over seeds 1-10, the full heading (+-pi)
over seeds 1-20, and, as the baseline in the same process, the narrow heading with MRPT's own
likelihood field (laser_model_type mrpt_likelihood_field) over seeds 1-10, whose CPU time per
update the others are divided by. Prints the table, writes a CSV of every seed and a PNG of the
errors over time.

    bench/amcl_protocol.py [--map YAML --resolution M] [--out DIR]
"""
import argparse
import csv
import dataclasses
import math
import os
import sys
import time

import cv2
import numpy as np

from canopy_mcl.experiments import map_drive

SHARED = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data", "real")
CEARLAB = os.path.join(SHARED, "cearlab_maps", "map_canopies.pgm")

# ROS amcl (noetic source, Release) through the same harness, as measured once: not
# measured by this bench (no amcl in Debian), shown beside our figures.
AMCL = {"narrow": dict(converged="10/10", settling=0.73, in_band=0.89, error=0.059, final=0.120, ms=43.9),
        "full": dict(converged="10/10", settling=1.52, in_band=0.79, error=0.054, final=0.113, ms=50.0)}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--map", default=CEARLAB, help="map image (PGM, non-zero = canopy); default the CearLab map")
    p.add_argument("--resolution", type=float, default=0.05,
                   help="m/px (the CearLab YAML's 0.0125 is a placeholder: the map is 0.05 m/px)")
    p.add_argument("--out", default=os.path.join("build", "bench"), help="folder of the CSV and PNG")
    args = p.parse_args(argv)
    if not os.path.isfile(args.map):
        print(f"amcl protocol: skipped, no map at {args.map} (the shared real data is absent)")
        return 0
    image = cv2.imread(args.map, cv2.IMREAD_UNCHANGED)
    drive = map_drive.column_drive(image, args.resolution)
    print(f"map {os.path.basename(args.map)} {image.shape[1]} x {image.shape[0]} px at {args.resolution} m/px; "
          f"column {map_drive.freest_column(image)}, {len(drive.poses)} steps at {drive.rate:g} Hz")
    cases = [("narrow", {}, range(1, 11)),
             ("full", {"initial_heading_min": -math.pi, "initial_heading_max": math.pi}, range(1, 21)),
             ("narrow, MRPT's field (baseline)", {"laser_model_type": "mrpt_likelihood_field"}, range(1, 11))]
    rows, results = [], {}
    for name, params, seeds in cases:
        t0 = time.perf_counter()
        results[name] = map_drive.seeds(image, args.resolution, drive, params, seeds)
        s = map_drive.summary(results[name])
        rows.append((name, s))
        print(f"  {name}: {len(seeds)} seeds in {time.perf_counter() - t0:.0f} s", flush=True)
    base_ms = rows[2][1]["ms_per_update"]
    print("\n| | converged | settling s (median) | in-band | error after settling m: at updates / every step / held "
          "| final m (held) | CPU ms per update (mean) | ratio to MRPT's field |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, s in rows:
        print(f"| canopy_mcl, {name} | {s['converged']}/{s['seeds']} | {s['settling_median']:.2f} | {s['in_band']:.2f} "
              f"| {s['error_at_updates']:.3f} / {s['error_after_settling']:.3f} / {s['held_error_after_settling']:.3f} "
              f"| {s['final_error']:.3f} | {s['ms_per_update']:.2f} | {s['ms_per_update'] / base_ms:.2f} |")
    for name, a in AMCL.items():
        print(f"| ROS amcl, {name} (the separate harness, not this run) | {a['converged']} | {a['settling']:.2f} | "
              f"{a['in_band']:.2f} | {a['error']:.3f} | {a['final']:.3f} | {a['ms']:.1f} | |")
    os.makedirs(args.out, exist_ok=True)
    csv_path = os.path.join(args.out, "amcl_protocol.csv")
    fields = [f.name for f in dataclasses.fields(map_drive.SeedResult) if f.name != "run"]
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["case"] + fields)
        for name, rs in results.items():
            for r in rs:
                w.writerow([name] + [getattr(r, k) for k in fields])
    png = os.path.join(args.out, "amcl_protocol.png")
    plot(results, png)
    print(f"per seed: {csv_path}; errors over time: {png}")
    return 0


def plot(results, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = [n for n in results if "baseline" not in n]
    fig, axes = plt.subplots(1, len(names), figsize=(6 * len(names), 4), sharey=True)
    for ax, name in zip(axes, names):
        for r in results[name]:
            ax.plot(r.run.times, np.minimum(r.run.pose_errors, 30), lw=0.8, alpha=0.7)
        ax.axhline(1.0, color="k", ls="--", lw=0.8)
        ax.set_yscale("log")
        ax.set_title(f"{name} heading: {len(results[name])} seeds")
        ax.set_xlabel("time (s)")
    axes[0].set_ylabel("error of the pose at every step (m)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
