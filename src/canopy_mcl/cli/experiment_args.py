"""Command-line options shared by the experiment tools (run_experiment, record_flight): the
image pair, the trajectory, the noise, and the Scene and Trajectory they describe."""
import os
import time
from dataclasses import replace

import numpy as np

from canopy_mcl.perception.georeference import GeoreferenceError
from canopy_mcl.perception.imagery import read_top_view
from canopy_mcl.cli.common import ToolError, add_scale_args, scale_from
from canopy_mcl.experiments import camera_flight
from canopy_mcl.experiments.scene import ExperimentError, prepare_scene
from canopy_mcl.experiments.noise import NoiseModel
from canopy_mcl.experiments.trajectories import DEFAULT_RATE, DEFAULT_SPEED, TRAJECTORIES, TrajectoryError, read_csv
from canopy_mcl.experiments.trunks import PLOT_A_RADIUS
from canopy_mcl.experiments.vehicles import DEFAULT_VEHICLE, VEHICLES


def add_scene_args(p):
    p.add_argument("--map-image", required=True, help="the high-altitude image the map is built from")
    p.add_argument("--tracking-image", required=True,
                   help="another image of the same orchard; the scans are cast on it")
    add_scale_args(p, "both images", "the map image's GeoTIFF")
    p.add_argument("--registration", choices=("auto", "none"), default="auto",
                   help="'none' when the tracking image is already aligned to the map image")
    p.add_argument("--trunk-radius", type=float, nargs=2, default=PLOT_A_RADIUS, metavar=("MEAN", "STD"),
                   help="m, the trunk reference's radius (paper plot A)")
    p.add_argument("--seed", type=int, default=1, help="drives the trunk draw, the planner, the noise "
                   "and the filter (repetition k uses seed + k)")


def add_trajectory_args(p):
    t = p.add_mutually_exclusive_group(required=True)
    t.add_argument("--trajectory", choices=TRAJECTORIES,
                   help="one of the paper's trajectories (they follow the rows), or 'coverage': a lawnmower "
                        "sweep of the open ground, on any map")
    t.add_argument("--trajectory-csv", metavar="FILE", help="your own: t,x,y,yaw per step (map metres; or in "
                   "--trajectory-crs)")
    t.add_argument("--waypoints", metavar="LIST",
                   help="your own, planned through comma-separated tree labels, e.g. '4-5/start,4-5/F,3-4/F', "
                        "or map metres X:Y (x right, y up from the image's bottom-left), e.g. '12:30,80:30'")
    p.add_argument("--trajectory-crs", metavar="CRS",
                   help="the CSV's x, y in this CRS (e.g. EPSG:32633: easting, northing; EPSG:4326: longitude, "
                        "latitude), yaw from grid east: an RTK track, placed by the map image's georeference")
    p.add_argument("--speed", type=float, default=DEFAULT_SPEED, help="m/s (planned trajectories)")
    p.add_argument("--rate", type=float, default=DEFAULT_RATE, help="steps (odometry, scans) per second")
    p.add_argument("--vehicle", choices=VEHICLES, default=DEFAULT_VEHICLE,
                   help="omni: the paper's vehicle, heading 0 throughout (default); diff: a differential-"
                        "drive robot, its heading along the path, turning on the spot at sharp turns "
                        "(planned trajectories; a CSV's yaw is its own), and the filter's motion model "
                        "diff-corrected unless --params names one")


# The noise options in NoiseModel's field order: flag, metavar, help.
NOISE_OPTIONS = (("--scan-noise", "SIGMA", "on every range"), ("--odom-sigma-x", "M", "slippage"),
                 ("--odom-sigma-y", "M", "slippage"), ("--odom-mu-x", "M", "drift"), ("--odom-mu-y", "M", "drift"))


def add_noise_args(p):
    n = p.add_argument_group("noise, per step (paper section III), m")
    for flag, metavar, help_text in NOISE_OPTIONS:
        n.add_argument(flag, type=float, default=0.0, metavar=metavar, help=help_text)


def add_camera_args(p):
    p.add_argument("--camera", choices=tuple(camera_flight.CAMERAS), default=camera_flight.DEFAULT_CAMERA,
                   help="; ".join(f"{name}: {what}" for name, what in camera_flight.CAMERAS.items()))
    p.add_argument("--flight", metavar="PROFILE.yaml",
                   help="the UAV's flight and camera (--camera perspective; default config/flight_default.yaml's "
                        "values: every key is documented there)")


def camera_from(args):
    """The flight profile of --camera perspective (None for ortho); ToolError on a bad one."""
    if args.camera != "perspective":
        if args.flight:
            raise ToolError("--flight applies to --camera perspective")
        return None
    try:
        return camera_flight.FlightProfile.load(args.flight) if args.flight else camera_flight.FlightProfile()
    except (OSError, ValueError) as e:
        raise ToolError(f"--flight: {e}") from None


def noise_from(args):
    return NoiseModel(*(getattr(args, flag[2:].replace("-", "_")) for flag, _, _ in NOISE_OPTIONS))


def scene_from(args, log=print):
    """The Scene of the image pair (registration, masks, maps, geometry), with a one-line report.
    Sets args.resolution when it was read from the map image or calibrated, and
    args.georeference (the map image's, or None)."""
    t0 = time.perf_counter()
    map_view, tracking_view = read_top_view(args.map_image), read_top_view(args.tracking_image)
    args.resolution = scale_from(args, map_view, log)
    args.georeference = map_view.georeference   # the map frame on the Earth, or None
    try:
        scene = prepare_scene(map_view.bgr, tracking_view.bgr, args.resolution, args.registration,
                              tuple(args.trunk_radius), args.seed, map_view.valid, tracking_view.valid)
    except ExperimentError as e:
        raise ToolError(f"{args.map_image}: {e}") from None
    reg, g = scene.registration, scene.geometry
    reg_text = (f"registered with {reg['inliers']} inliers, residual {reg['residual_px']:.2f} px"
                if reg["method"] == "auto" else "taken as aligned")
    if g is None:
        rows = f"no rows ({scene.geometry_error})"
    else:
        rows = (f"{g.rows} rows x {g.columns} columns{' (offset rows)' if g.offset_rows else ''}, tree spacing "
                f"{g.tree_spacing:.2f} m, row spacing {g.row_spacing:.2f} m{'; ' + g.note if g.note else ''}")
    log(f"scene: tracking image {reg_text}; {rows} ({time.perf_counter() - t0:.1f} s)")
    return scene


def trajectory_from(args, scene, log=print):
    if args.trajectory_csv:
        trajectory = read_csv(args.trajectory_csv)
        if args.trajectory_crs:
            trajectory = _from_crs(trajectory, args.trajectory_crs, getattr(args, "georeference", None),
                                   args.map_image)
    elif args.trajectory_crs:
        raise ToolError("--trajectory-crs goes with --trajectory-csv")
    else:
        waypoints = [w for w in args.waypoints.split(",") if w.strip()] if args.waypoints is not None else None
        if waypoints is not None and len(waypoints) < 2:
            raise TrajectoryError(f"--waypoints '{args.waypoints}': {len(waypoints)} waypoint(s), at least 2 needed "
                                  "(a start and a goal)")
        trajectory = scene.trajectory(args.trajectory or "waypoints", args.vehicle, args.seed, args.speed, args.rate,
                                      waypoints)
    log(f"trajectory {trajectory.name}: {trajectory.length:.0f} m, {trajectory.duration:.0f} s at "
        f"{trajectory.rate:g} Hz{', ' + args.vehicle + ' drive' if not args.trajectory_csv else ''}")
    return trajectory


def _from_crs(trajectory, crs, georeference, map_image):
    """A trajectory read in `crs` (x easting or longitude, y northing or latitude, yaw from grid
    east) in map coordinates, through the map image's georeference."""
    if georeference is None:
        raise ToolError(f"--trajectory-crs {crs}: the map image {map_image} has no georeference to place it with")
    try:
        x, y = georeference.from_other(crs, trajectory.poses[:, 0], trajectory.poses[:, 1])
    except GeoreferenceError as e:
        raise ToolError(f"--trajectory-crs: {e}") from None
    poses = np.column_stack([x, y, georeference.heading_from_grid(trajectory.poses[:, 2])])
    if not np.isfinite(poses).all():
        raise ToolError(f"--trajectory-csv: some poses do not project from {crs} (are they in that CRS?)")
    return replace(trajectory, poses=poses)


def scene_inputs(args):
    """What experiment.json records about the inputs."""
    return {"map_image": os.path.abspath(args.map_image), "tracking_image": os.path.abspath(args.tracking_image),
            "resolution": args.resolution, "registration": args.registration,
            "trunk_radius": list(args.trunk_radius), "vehicle": args.vehicle}
