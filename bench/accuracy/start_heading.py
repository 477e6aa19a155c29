#!/usr/bin/env python3
"""Does the full-heading global start find the robot whichever way it faces?

On one shared real image (../shared/data/real/NAME.tif, the resolution read from the GeoTIFF),
one planned trajectory's first seconds are driven by a robot that never turns, at each of a
list of constant headings (the paper's vehicle is heading 0; a robot driving its aisle faces
along the rows). Each heading runs SEEDS seeded repetitions of the canopies instance from a
+-pi global start, the tracking image in the map's own light or under other light
(evaluation.other_light). Prints a Markdown table: heading, repetitions never found (in-band
rate below 0.5 over those seconds), mean in-band rate.

    python3 bench/accuracy/start_heading.py NAME [--trajectory wide_passage] [--light same|other]
        [--headings 0,1.18,1.57,3.14] [--seeds 30] [--seconds 60]
"""
import argparse
import os
import sys

REAL = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "shared", "data", "real")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("image", help="a GeoTIFF's name in ../shared/data/real, without .tif")
    p.add_argument("--trajectory", default="wide_passage")
    p.add_argument("--light", choices=("same", "other"), default="other")
    p.add_argument("--headings", default="0,1.18,1.57,3.14", help="constant headings (rad), comma-separated")
    p.add_argument("--seeds", type=int, default=30)
    p.add_argument("--seconds", type=float, default=60.0, help="the trajectory's first seconds")
    args = p.parse_args(argv)
    path = os.path.join(REAL, args.image + ".tif")
    if not os.path.exists(path):
        sys.exit(f"start_heading: no image {path}")
    try:
        headings = [float(h) for h in args.headings.split(",")]
    except ValueError:
        sys.exit(f"start_heading: --headings must be numbers (rad), got '{args.headings}'")
    if args.seeds < 1 or not args.seconds > 0:
        sys.exit("start_heading: --seeds must be >= 1 and --seconds > 0")

    import numpy as np
    from canopy_mcl.experiments import metrics
    from canopy_mcl.experiments.noise import NoiseModel
    from canopy_mcl.experiments.runner import run_repetition
    from canopy_mcl.experiments.scene import prepare_scene
    from canopy_mcl.experiments.trajectories import TrajectoryError
    from canopy_mcl.localization.parameters import heading
    from canopy_mcl.perception.evaluation import other_light
    from canopy_mcl.perception.imagery import read_top_view

    view = read_top_view(path)
    tracking = view.bgr if args.light == "same" else other_light(view.bgr, view.valid)
    scene = prepare_scene(view.bgr, tracking, view.resolution, "none", map_valid=view.valid,
                          tracking_valid=view.valid)
    try:
        traj = scene.trajectory(args.trajectory)
    except TrajectoryError as e:
        sys.exit(f"start_heading: {e}")
    traj.poses = traj.poses[:max(2, int(args.seconds * traj.rate))].copy()
    print(f"{args.image}, {args.trajectory}, {args.light} light, first {traj.poses.shape[0] / traj.rate:.0f} s, "
          f"seeds 1-{args.seeds}, heading +-pi", file=sys.stderr, flush=True)
    print("| heading (rad) | never found | mean in-band rate |")
    print("| --- | --- | --- |")
    for h in headings:
        traj.poses[:, 2] = h
        in_band = []
        for seed in range(1, args.seeds + 1):
            r = run_repetition(scene, "canopies", traj, NoiseModel(), seed, heading("full"))
            in_band.append(metrics.compute([r.as_metrics_input()]).in_band_rate)
            print(f"  heading {h:.2f}: {seed}/{args.seeds}", end="\r", file=sys.stderr, flush=True)
        print(file=sys.stderr)
        never = sum(v < 0.5 for v in in_band)
        print(f"| {h:.2f} | {never} of {args.seeds} | {np.mean(in_band):.3f} |", flush=True)


if __name__ == "__main__":
    main()
