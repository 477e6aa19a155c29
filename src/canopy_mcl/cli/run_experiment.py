"""run_experiment: one experiment of the paper's protocol, offline, as fast as the machine allows.

A map image and a tracking image of the same orchard (registered automatically), a trajectory
(one of the paper's five, planned on the map, or your own CSV or waypoints), both instances
(canopies and the trunk reference), N seeded repetitions from global initialisation. Writes
per-repetition CSVs, metrics.json, trajectory.png and error.png into --out; the folder appears
only once every repetition has finished.
"""
import argparse
import os
import time

import yaml

from canopy_mcl.cli.common import ToolError, read_bgr
from canopy_mcl.experiment import INSTANCES, prepare_scene, run_experiment
from canopy_mcl.sensor_noise import NoiseModel
from canopy_mcl.trajectories import DEFAULT_RATE, DEFAULT_SPEED, TRAJECTORIES, plan, read_csv
from canopy_mcl.trunks import PLOT_A_RADIUS


def parser():
    p = argparse.ArgumentParser(prog="run_experiment", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--map-image", required=True, help="the high-altitude image the map is built from")
    p.add_argument("--tracking-image", required=True,
                   help="another image of the same orchard; the scans are cast on it")
    p.add_argument("--resolution", type=float, required=True, help="metres per pixel of both images")
    t = p.add_mutually_exclusive_group(required=True)
    t.add_argument("--trajectory", choices=TRAJECTORIES, help="one of the paper's trajectories")
    t.add_argument("--trajectory-csv", metavar="FILE", help="your own: t,x,y,yaw per step (map metres)")
    t.add_argument("--waypoints", metavar="LIST",
                   help="your own, planned through comma-separated labels, e.g. '4-5/start,4-5/F,3-4/F'")
    p.add_argument("--instance", choices=INSTANCES + ("both",), default="both")
    p.add_argument("--repetitions", type=int, default=10)
    p.add_argument("--seed", type=int, default=1, help="repetition k uses seed + k")
    p.add_argument("--speed", type=float, default=DEFAULT_SPEED, help="m/s (planned trajectories)")
    p.add_argument("--rate", type=float, default=DEFAULT_RATE, help="stream frames per second")
    n = p.add_argument_group("noise, per step (paper section III)")
    n.add_argument("--scan-noise", type=float, default=0.0, metavar="SIGMA", help="m on every range")
    n.add_argument("--odom-sigma-x", type=float, default=0.0, help="m, slippage")
    n.add_argument("--odom-sigma-y", type=float, default=0.0, help="m, slippage")
    n.add_argument("--odom-mu-x", type=float, default=0.0, help="m, drift")
    n.add_argument("--odom-mu-y", type=float, default=0.0, help="m, drift")
    p.add_argument("--registration", choices=("auto", "none"), default="auto",
                   help="'none' when the tracking image is already aligned to the map image")
    p.add_argument("--trunk-radius", type=float, nargs=2, default=PLOT_A_RADIUS, metavar=("MEAN", "STD"),
                   help="m, the trunk reference's radius (paper plot A)")
    p.add_argument("--params", metavar="YAML",
                   help="localization parameters overriding the paper's (amcl names, as config/localization.yaml)")
    p.add_argument("--out", required=True, help="output folder (must not hold results, see --overwrite)")
    p.add_argument("--overwrite", action="store_true", help="replace the results already in --out")
    return p


def _params(path):
    if not path:
        return None
    if not os.path.isfile(path):
        raise ToolError(f"{path}: no such parameter file")
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    if not isinstance(data, dict):
        raise ToolError(f"{path}: expected a mapping of parameter names to values")
    return data


def main(argv=None):
    args = parser().parse_args(argv)
    if args.repetitions < 1:
        raise ToolError(f"--repetitions must be >= 1, got {args.repetitions}")
    out = os.path.abspath(args.out)
    if os.path.exists(out) and os.listdir(out) and not args.overwrite:
        raise ToolError(f"{out} already holds results (use --overwrite to replace them)")
    noise = NoiseModel(args.scan_noise, args.odom_sigma_x, args.odom_sigma_y, args.odom_mu_x, args.odom_mu_y)
    params = _params(args.params)
    map_bgr, tracking_bgr = read_bgr(args.map_image), read_bgr(args.tracking_image)
    t0 = time.perf_counter()
    scene = prepare_scene(map_bgr, tracking_bgr, args.resolution, args.registration,
                          tuple(args.trunk_radius), args.seed)
    reg = scene.registration
    reg_text = (f"registered with {reg['inliers']} inliers, residual {reg['residual_px']:.2f} px"
                if reg["method"] == "auto" else "taken as aligned")
    g = scene.geometry
    print(f"scene: tracking image {reg_text}; {g.rows} rows x {g.columns} columns, tree spacing "
          f"{g.tree_spacing:.2f} m, row spacing {g.row_spacing:.2f} m ({time.perf_counter() - t0:.1f} s)")
    if args.trajectory_csv:
        trajectory = read_csv(args.trajectory_csv)
    else:
        waypoints = [w for w in args.waypoints.split(",") if w.strip()] if args.waypoints else None
        trajectory = plan(args.trajectory or "waypoints", g, scene.cost, args.resolution, args.speed,
                          args.rate, args.seed, waypoints)
    print(f"trajectory {trajectory.name}: {trajectory.length:.0f} m, {trajectory.duration:.0f} s at "
          f"{trajectory.rate:g} Hz; noise: {noise.describe()}")
    instances = INSTANCES if args.instance == "both" else (args.instance,)
    results = run_experiment(scene, trajectory, out, instances, args.repetitions, noise, args.seed,
                             params, args.overwrite, inputs={
                                 "map_image": os.path.abspath(args.map_image),
                                 "tracking_image": os.path.abspath(args.tracking_image),
                                 "resolution": args.resolution, "trunk_radius": list(args.trunk_radius)})
    print(format_table(results))
    print(f"results in {out}: metrics.json, <instance>/repetition_NN.csv; pictures "
          f"{os.path.join(out, 'trajectory.png')}, {os.path.join(out, 'error.png')}")
    return 0


def format_table(results):
    """Markdown table, one column per instance."""
    rows = [("convergence rate", "convergence_rate", "{:.2f}"), ("in-band rate", "in_band_rate", "{:.2f}"),
            ("settling time (s)", "settling_time", "{:.1f}"), ("uncertainty (m^2)", "uncertainty", "{:.3f}"),
            ("variance (m)", "variance", "{:.3f}"), ("valid-scan rate", "valid_scan_rate", "{:.2f}"),
            ("error after settling (m)", "error_after_settling", "{:.3f}"),
            ("final error (m)", "final_error", "{:.3f}")]
    names = list(results)
    lines = ["| metric | " + " | ".join(names) + " |", "| --- |" + " --- |" * len(names)]
    for label, key, fmt in rows:
        cells = []
        for n in names:
            v = getattr(results[n], key)
            cells.append("-" if v is None else fmt.format(v))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
