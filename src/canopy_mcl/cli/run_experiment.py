"""run_experiment: one experiment of the paper's protocol, offline, as fast as the machine allows.

A map image and a tracking image of the same orchard (registered automatically), a trajectory
(one of the paper's five, planned on the map, or your own CSV or waypoints), both instances
(canopies and the trunk reference), N seeded repetitions from global initialisation. Writes
per-repetition CSVs, metrics.json, trajectory.png and error.png into --out; the folder appears
only once every repetition has finished.
"""
import os

import yaml

from canopy_mcl.cli.common import ToolError, tool_parser
from canopy_mcl.cli.experiment_args import (add_camera_args, add_noise_args, add_scene_args, add_trajectory_args,
                                            camera_from, noise_from, scene_from, scene_inputs, trajectory_from)
from canopy_mcl.experiments import metrics
from canopy_mcl.localization import parameters
from canopy_mcl.experiments.runner import run_experiment
from canopy_mcl.experiments.scene import INSTANCES


def parser():
    p = tool_parser("run_experiment", __doc__)
    add_scene_args(p)
    add_trajectory_args(p)
    p.add_argument("--instance", choices=INSTANCES + ("both",), default="both")
    p.add_argument("--repetitions", type=int, default=10)
    add_noise_args(p)
    add_camera_args(p)
    p.add_argument("--canopy-height", type=float, default=None, metavar="M",
                   help="--camera perspective: the crowns' widest part, as the VirtualScanNodelet's ~canopy_height "
                        "(default its default)")
    p.add_argument("--canopy-relief", type=float, default=None, metavar="M",
                   help="--camera perspective: how much higher the crowns' far sides are seen at a 45-degree view, "
                        "as ~canopy_relief (default its default)")
    p.add_argument("--params", metavar="YAML",
                   help="localization parameters overriding the paper's (amcl names, as config/localization.yaml)")
    p.add_argument("--heading", choices=("narrow", "full"), default=None,
                   help="heading range of the global start: narrow, the paper's +-0.087 rad (default), "
                        "or full, +-pi (an unknown heading)")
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
    noise = noise_from(args)
    params = _params(args.params)
    if args.heading:
        try:
            params = parameters.with_heading(params, args.heading)
        except ValueError as e:
            raise ToolError(f"--heading: {e}") from None
    params = parameters.with_vehicle(params, args.vehicle)
    profile = camera_from(args)
    for name, value in (("--canopy-height", args.canopy_height), ("--canopy-relief", args.canopy_relief)):
        if value is not None and (profile is None or not value >= 0):
            raise ToolError(f"{name}: metres >= 0, with --camera perspective")
    scene = scene_from(args)
    trajectory = trajectory_from(args, scene)
    print(f"noise: {noise.describe()}")
    frames = None
    if profile is not None:   # the same frames for every repetition: the filter's seeds differ
        from canopy_mcl.experiments.camera_flight import frame_scans
        print(f"camera: rendering {trajectory.duration * profile.frame_rate_hz:.0f} frames of "
              f"{profile.width_px} x {profile.height_px} px")
        frames = frame_scans(scene.tracking_aligned, scene.scan_masks["canopies"], scene.resolution,
                             trajectory.poses, trajectory.rate, profile, args.canopy_height, args.canopy_relief,
                             progress=print)
    instances = INSTANCES if args.instance == "both" else (args.instance,)
    results = run_experiment(scene, trajectory, out, instances, args.repetitions, noise, args.seed,
                             params, args.overwrite, inputs=scene_inputs(args), georeference=args.georeference,
                             frames=frames)
    print(metrics.format_table(results))
    print(f"results in {out}: metrics.json, <instance>/repetition_NN.csv; pictures "
          f"{os.path.join(out, 'trajectory.png')}, {os.path.join(out, 'error.png')}"
          + (f"; tracks {os.path.join(out, 'tracks.geojson')}" if args.georeference else ""))
    return 0
