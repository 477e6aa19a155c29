#!/usr/bin/env python3
"""Experiments on the shared real orchard images, offline.

For each image in ../shared/data/real (the seven labelled Puglia parcels and geosam2; the
resolution read from the GeoTIFF), the map image is the image itself and the tracking image is
(a) the image itself and (b) the image under other light (evaluation.other_light: 0.75 exposure,
+-8 % warmer white balance, 0.7 px blur, JPEG quality 70). Every named trajectory that the
image's geometry supports is planned and run: canopies instance, N seeded repetitions from global
localization, the paper's parameters (with --heading full, an unknown heading: +-pi; with
--vehicle diff, a differential-drive robot that turns, its filter diff-corrected). Prints a
Markdown table (image, tracking, trajectory, convergence, in-band rate, error after settling,
settling time) and writes it, with each experiment's results and pictures, under OUT.

    python3 bench/accuracy/real_image_experiments.py OUT [--repetitions 10] [--trajectories wide_passage,...]
        [--images olive_puglia_229,...|all] [--heading narrow|full] [--vehicle omni|diff] [--jobs N]
        [--camera ortho|perspective] [--flight PROFILE.yaml]

--images all: every GeoTIFF in ../shared/data/real (the 35 Puglia parcels and geosam2).
--camera perspective [--flight PROFILE.yaml]: the scans come from a camera flying the profile
over the tracking image, its crowns raised (experiments.camera_flight), as run_experiment's.
"""
import argparse
import os
import sys
import time

REAL = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "shared", "data", "real")
IMAGES = ["olive_puglia_229", "olive_puglia_6", "olive_puglia_27", "olive_puglia_59", "olive_puglia_156",
          "olive_puglia_501", "olive_puglia_611", "geosam2_google_small_orchard"]


def image_condition(job):
    """The rows of one image under one light: every trajectory's experiment."""
    name, condition, args = job
    from canopy_mcl.perception.evaluation import other_light
    from canopy_mcl.experiments.runner import run_experiment
    from canopy_mcl.experiments.scene import ExperimentError, prepare_scene
    from canopy_mcl.perception.imagery import read_top_view
    from canopy_mcl.experiments.trajectories import TrajectoryError
    from canopy_mcl.localization.parameters import heading, with_vehicle
    view = read_top_view(os.path.join(REAL, name + ".tif"))
    tracking = view.bgr if condition == "same" else other_light(view.bgr, view.valid)
    t0 = time.perf_counter()
    rows = []
    try:
        scene = prepare_scene(view.bgr, tracking, view.resolution, "none", map_valid=view.valid,
                              tracking_valid=view.valid)
    except ExperimentError as e:
        return [f"| {name} | {condition} | - | - | scene refused: {e} | | | |"]
    params = with_vehicle(heading(args.heading), args.vehicle)
    flight = None
    if args.camera == "perspective":   # one camera over the tracking image for every trajectory
        from canopy_mcl.experiments.camera_flight import FlightCamera, FlightProfile
        flight = FlightCamera(scene.tracking_aligned, scene.scan_masks["canopies"], scene.resolution,
                              FlightProfile.load(args.flight) if args.flight else FlightProfile())
    for traj_name in args.trajectories.split(","):
        try:
            traj = scene.trajectory(traj_name, args.vehicle)
        except TrajectoryError as e:
            rows.append(f"| {name} | {condition} | {traj_name} | - | not supported: {e} | | | |")
            continue
        out = os.path.join(args.out, name, condition.replace(" ", "_"), traj_name)
        frames = flight.scans(traj.poses, traj.rate) if flight else None   # rendered once per trajectory
        m = run_experiment(scene, traj, out, ("canopies",), args.repetitions, overwrite=True,
                           params=params, progress=None, frames=frames)["canopies"]
        fmt = lambda v, f: "-" if v is None else f.format(v)
        rows.append(f"| {name} | {condition} | {traj_name} | {traj.length:.0f} | "
                    f"{round(m.convergence_rate * args.repetitions)}/{args.repetitions} | "
                    f"{fmt(m.in_band_rate, '{:.3f}')} | {fmt(m.error_after_settling, '{:.3f}')} | "
                    f"{fmt(m.settling_time, '{:.1f}')} |")
        print(rows[-1], flush=True)
    print(f"  ({name}, {condition}: {time.perf_counter() - t0:.0f} s)", flush=True)
    return rows


def main(argv=None):
    from concurrent.futures import ProcessPoolExecutor
    from canopy_mcl.experiments.trajectories import TRAJECTORIES
    from canopy_mcl.experiments.vehicles import VEHICLES
    from canopy_mcl.localization.parameters import HEADINGS
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out")
    p.add_argument("--repetitions", type=int, default=10)
    p.add_argument("--trajectories", default=",".join(TRAJECTORIES))
    p.add_argument("--images", default=",".join(IMAGES))
    p.add_argument("--heading", choices=HEADINGS, default="narrow", help="the start's heading range")
    p.add_argument("--vehicle", choices=VEHICLES, default="omni", help="how the robot drives (and its motion model)")
    p.add_argument("--jobs", type=int, default=1, help="images (and lights) in parallel")
    p.add_argument("--camera", choices=("ortho", "perspective"), default="ortho",
                   help="perspective: the scans from a camera flying --flight over the tracking image")
    p.add_argument("--flight", metavar="PROFILE.yaml", help="with --camera perspective (default: the default profile)")
    args = p.parse_args(argv)
    if not os.path.isdir(REAL):
        print(f"no real data at {REAL}", file=sys.stderr)
        return 2
    names = (sorted(f[:-4] for f in os.listdir(REAL) if f.endswith(".tif")) if args.images == "all"
             else args.images.split(","))
    rows = ["| image | tracking | trajectory | length m | converged | in-band rate | error after settling m | settling s |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    jobs = [(name, condition, args) for name in names for condition in ("same", "other light")]
    with ProcessPoolExecutor(max(1, args.jobs)) as pool:
        for part in pool.map(image_condition, jobs):
            rows += part
    write_table(args.out, rows)
    return 0


def write_table(out, rows):
    """The Markdown table's rows into OUT/table.md, and printed whole."""
    table = "\n".join(rows)
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "table.md"), "w") as f:
        f.write(table + "\n")
    print(table)


if __name__ == "__main__":
    sys.exit(main())
