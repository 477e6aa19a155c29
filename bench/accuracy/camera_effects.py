#!/usr/bin/env python3
"""What each effect of a camera that flies costs the filter, and what the relief handling buys.

On the demo orchard's plots (synthetic, generated into OUT, or --orchards from a campaign's
DIR/orchards), each experiment (a pair, a trajectory, a differential-drive robot, a full-heading
start) runs N repetitions with orthophoto crops, with the default flight profile
(config/flight_default.yaml), with the default profile less one effect at a time (altitude
drift, tilt, yaw drift and turns, relief: flat crowns, blur, lens distortion, the vehicle off
the frame's centre), with every effect off, and with the default profile scanned on one plane
only (the ground, or canopy_height with no relief). The flights are rendered as the campaigns
render them (camera_flight.frame_scans), once per experiment and variant.

    python3 bench/accuracy/camera_effects.py OUT [--pairs plot_a:0-1,plot_b:0-2] [--trajectories narrow_passage,fork_patrol]
                                        [--repetitions 3]

Prints a Markdown table (means over the experiments; the error's spread over their repetitions)
and writes it, with camera_effects.png (the error after settling of each variant), under OUT;
each experiment's figures under a variant are kept in OUT/rows/, so that a rerun resumes.
"""
import argparse
import dataclasses
import json
import os
import sys
import time

import numpy as np

EFFECTS = [   # (name, profile changes, front end planes (canopy_height, canopy_relief) or None)
    ("default profile", {}, None),
    ("no altitude drift", {"altitude_drift_m": 0.0}, None),
    ("no tilt", {"tilt_max_deg": 0.0}, None),
    ("no yaw drift or turns", {"yaw_drift_deg_per_min": 0.0, "turn_with_robot": False}, None),
    ("no relief (flat crowns), front end on the ground", {"crown_height_m": 0.0, "crown_base_m": 0.0,
                                                         "crown_bottom_m": 0.0}, (0.0, 0.0)),
    ("flat crowns, front end at 1.5 m (a wrong canopy_height)", {"crown_height_m": 0.0, "crown_base_m": 0.0,
                                                                "crown_bottom_m": 0.0}, None),
    ("no motion blur", {"motion_blur_px": 0.0}, None),
    ("no lens distortion", {"distortion": (0.0, 0.0, 0.0, 0.0, 0.0)}, None),
    ("vehicle at the centre, no lag", {"lag_s": 0.0, "frame_middle": 0.01}, None),
    ("every effect off", {"altitude_drift_m": 0.0, "tilt_max_deg": 0.0, "yaw_drift_deg_per_min": 0.0,
                          "turn_with_robot": False, "crown_height_m": 0.0, "crown_base_m": 0.0, "crown_bottom_m": 0.0,
                          "motion_blur_px": 0.0, "distortion": (0.0, 0.0, 0.0, 0.0, 0.0), "lag_s": 0.0,
                          "frame_middle": 0.01}, (0.0, 0.0)),
    ("relief handling off: the ground plane", {}, (0.0, 0.0)),
    ("relief handling off: one plane at 1.5 m", {}, (1.5, 0.0)),
    ("canopy_height 0.5 m too low (1 m)", {}, (1.0, 1.0)),
    ("canopy_height 0.5 m too high (2 m)", {}, (2.0, 1.0)),
]


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out")
    p.add_argument("--pairs", default="plot_a:0-1,plot_b:0-2",
                   help="ORCHARD:MAP-TRACKING, comma-separated (plot_a: seed 1, plot_b: the campaigns' second plot)")
    p.add_argument("--trajectories", default="narrow_passage,fork_patrol")
    p.add_argument("--repetitions", type=int, default=3)
    p.add_argument("--orchards", help="a folder holding plot_a/ and plot_b/ (a campaign's DIR/orchards)")
    return p.parse_args(argv)


PLOTS = {"plot_a": dict(seed=1, spec={}), "plot_b": dict(seed=2, spec={"canopy_radius": 2.0, "missing_rate": 0.08})}


def orchard(args, name):
    import yaml
    from canopy_mcl.synthetic import DatasetRequest, OrchardSpec, write_dataset
    folder = os.path.join(args.orchards or os.path.join(args.out, "orchards"), name)
    if not os.path.exists(os.path.join(folder, "ground_truth.yaml")):
        write_dataset(DatasetRequest(out_dir=folder, seed=PLOTS[name]["seed"], snapshots=5,
                                     spec=OrchardSpec(**PLOTS[name]["spec"])), progress=lambda _: None)
    with open(os.path.join(folder, "ground_truth.yaml")) as f:
        return folder, yaml.safe_load(f)


def experiments(args):
    """(label, Scene, Trajectory) of each pair and trajectory, planned as the campaigns plan them."""
    import cv2
    from canopy_mcl.experiments.scene import prepare_scene
    for pair in args.pairs.split(","):
        name, snaps = pair.split(":")
        m, t = (int(k) for k in snaps.split("-"))
        folder, gt = orchard(args, name)
        images = [cv2.imread(os.path.join(folder, gt["snapshots"][k]["image"])) for k in (m, t)]
        scene = prepare_scene(images[0], images[1], float(gt["resolution"]), seed=1)
        for trajectory in args.trajectories.split(","):
            yield f"{name} {m}-{t} / {trajectory}", scene, scene.trajectory(trajectory, "diff", seed=1)


@dataclasses.dataclass
class Row:   # an experiment's figures under one variant (kept in OUT/rows/: a rerun resumes)
    convergence_rate: float
    in_band_rate: float
    error_after_settling: float   # nan when no repetition converged
    errors: list                  # per converged repetition


def measure(scene, trajectory, frames, repetitions):
    from canopy_mcl.experiments import metrics
    from canopy_mcl.experiments.noise import NoiseModel
    from canopy_mcl.experiments.runner import run_repetition
    from canopy_mcl.localization import parameters
    params = parameters.with_vehicle(parameters.with_heading({}, "full"), "diff")
    reps = [run_repetition(scene, "canopies", trajectory, NoiseModel(), 1 + k, params, frames)
            for k in range(repetitions)]
    per_rep = [metrics.compute([r.as_metrics_input()]) for r in reps]
    together = metrics.compute([r.as_metrics_input() for r in reps])
    errors = [m.error_after_settling for m in per_rep if m.error_after_settling is not None]
    e = together.error_after_settling
    return Row(together.convergence_rate, together.in_band_rate, float("nan") if e is None else e, errors)


def main(argv=None):
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    from canopy_mcl.experiments.camera_flight import FlightProfile, frame_scans
    default = FlightProfile.load(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "config",
                                              "flight_default.yaml"))
    variants = [("orthophoto crops", None, None)] + [(n, default.with_(**c), p) for n, c, p in EFFECTS]
    results = {name: [] for name, _, _ in variants}
    t0 = time.perf_counter()
    rows_dir = os.path.join(args.out, "rows")
    os.makedirs(rows_dir, exist_ok=True)
    for label, scene, trajectory in experiments(args):
        for name, profile, planes in variants:
            kept = os.path.join(rows_dir, f"{label}__{name}__{args.repetitions}.json".replace("/", "_").replace(" ", "_"))
            if os.path.exists(kept):
                with open(kept) as f:
                    row = Row(**json.load(f))
            else:
                frames = None
                if profile is not None:
                    frames = frame_scans(scene.tracking_aligned, scene.scan_masks["canopies"], scene.resolution,
                                         trajectory.poses, trajectory.rate, profile, *(planes or (None, None)))
                row = measure(scene, trajectory, frames, args.repetitions)
                with open(kept + ".part", "w") as f:
                    json.dump(dataclasses.asdict(row), f)
                os.replace(kept + ".part", kept)
            results[name].append(row)
            print(f"  {label:34s} {name:40s} converged {row.convergence_rate:.2f}, in-band {row.in_band_rate:.2f}, "
                  f"error {row.error_after_settling:.3f} m ({time.perf_counter() - t0:.0f} s)", flush=True)
    table = format_table(results, args)
    print(table)
    with open(os.path.join(args.out, "camera_effects.md"), "w") as f:
        f.write(table + "\n")
    plot(results, os.path.join(args.out, "camera_effects.png"))
    print(f"written: {os.path.join(args.out, 'camera_effects.md')}, {os.path.join(args.out, 'camera_effects.png')}")
    return 0


def _mean_error(rows):
    errors = [r.error_after_settling for r in rows if np.isfinite(r.error_after_settling)]
    return float(np.mean(errors)) if errors else float("nan")


def format_table(results, args):
    camera = _mean_error(results["default profile"])
    n = len(results["orthophoto crops"])
    lines = [f"{n} experiments ({args.pairs.replace(',', ', ')} x {args.trajectories.replace(',', ', ')}), "
             f"{args.repetitions} repetitions each; means over the experiments:", "",
             "| stream | convergence rate | in-band rate | error after settling (m) | spread over repetitions (m) "
             "| error / default profile's |", "| --- | --- | --- | --- | --- | --- |"]
    for name, rows in results.items():
        error = _mean_error(rows)
        spread = [max(r.errors) - min(r.errors) for r in rows if len(r.errors) > 1]
        lines.append(f"| {name} | {np.mean([r.convergence_rate for r in rows]):.2f} | "
                     f"{np.mean([r.in_band_rate for r in rows]):.3f} | {error:.3f} | "
                     f"{np.mean(spread) if spread else float('nan'):.3f} | {error / camera:.2f} |")
    return "\n".join(lines)


def plot(results, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = list(results)
    errors = [_mean_error(results[n]) for n in names]
    fig, ax = plt.subplots(figsize=(8, 0.4 * len(names) + 1.2))
    ax.barh(range(len(names)), errors, color=["grey"] + ["tab:blue"] * (len(names) - 1))
    ax.set_yticks(range(len(names)), names)
    ax.invert_yaxis()
    ax.set_xlabel("error after settling (m), mean over the experiments")
    ax.set_title("a camera that flies: each effect off in turn")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    sys.exit(main())
