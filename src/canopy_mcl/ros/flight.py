"""A flight as the ROS paths see it (ROS-free helpers): the low-altitude image frame around the
vehicle, and the per-step results rebuilt from the poses a localizer published."""
import numpy as np

from canopy_mcl.localization.simulation import RunResult


def crop_around(image, u, v, size):
    """size x size pixels of `image` centred on pixel (u, v) (size odd: the vehicle is the centre
    pixel); beyond the image, white (no data, never a canopy)."""
    if size % 2 != 1:
        raise ValueError(f"crop size must be odd (the vehicle is the centre pixel), got {size}")
    u0, v0 = int(round(u)) - (size - 1) // 2, int(round(v)) - (size - 1) // 2
    crop = np.full((size, size) + image.shape[2:], 255, image.dtype)
    h, w = image.shape[:2]
    x0, y0, x1, y1 = max(u0, 0), max(v0, 0), min(u0 + size, w), min(v0 + size, h)
    if x1 > x0 and y1 > y0:
        crop[y0 - v0:y1 - v0, x0 - u0:x1 - u0] = image[y0:y1, x0:x1]
    return crop


def run_from_poses(records, times, truth, scan_valid, tolerance=1e-6, odometry=None, stats=None, match="stamp"):
    """Per-step RunResult from published poses [(stamp, x, y, yaw, cov 3x3)]: each pose lands on
    the step with its stamp (`times`, the steps' stamps; match "at_or_after": on the first step
    at or after it, for a ground truth on its own clock, a GNSS receiver's), and is held until the
    next one, as the offline runner holds the estimate between filter updates. Other poses are
    ignored. With `odometry` ((N, 3) odom -> base_link at each step), also the pose a robot would
    use at each step (the core's composition, as the offline runner's). With `stats`
    [(stamp, converged, cluster_weight)] from FilterStats, the confidence flag, held likewise."""
    times = np.asarray(times, float)
    n = len(times)
    est = np.full((n, 3), np.nan)
    cov = np.full((n, 3, 3), np.nan)
    updated = np.zeros(n, bool)
    if match not in ("stamp", "at_or_after"):
        raise ValueError(f"match must be 'stamp' or 'at_or_after', got {match!r}")
    for r in records:
        i = int(np.searchsorted(times, r[0] - tolerance))
        if i < n and (match == "at_or_after" or abs(times[i] - r[0]) <= tolerance):
            est[i], cov[i], updated[i] = r[1:4], r[4], True
    for i in range(1, n):
        if not updated[i] and not np.isnan(est[i - 1, 0]):
            est[i], cov[i] = est[i - 1], cov[i - 1]
    converged = cluster_weight = None
    if stats is not None:
        converged, cluster_weight = np.zeros(n, bool), np.zeros(n)
        have = np.zeros(n, bool)
        for stamp, flag, weight in stats:
            i = int(np.searchsorted(times, stamp - tolerance))
            if i < n and abs(times[i] - stamp) <= tolerance:
                converged[i], cluster_weight[i], have[i] = flag, weight, True
        for i in range(1, n):
            if not have[i]:
                converged[i], cluster_weight[i] = converged[i - 1], cluster_weight[i - 1]
    poses = None
    if odometry is not None:
        from canopy_mcl import _core
        poses = _core.poses_at_every_step(est, updated, np.asarray(odometry, float))
    return RunResult(times=times - times[0], truth=np.asarray(truth, float), estimates=est,
                     covariances=cov, particles=np.zeros(n, np.int32),
                     scan_valid=np.asarray(scan_valid, bool), updated=updated, poses=poses,
                     converged=converged, cluster_weight=cluster_weight)


def record_narrow_passage(folder, seconds, frame_rate, vehicle="omni", flight_profile=None):
    """A flight bag for the ROS tests and the soak: the default synthetic orchard (seed 1, two
    snapshots) written into `folder`, and the first `seconds` of its narrow passage as `vehicle`
    drives it (experiments.vehicles) recorded with `rosrun canopy_mcl record_flight` at
    `frame_rate` images per second, or with `flight_profile` (a profile YAML) through its camera
    (--camera perspective, the profile's frame rate). Returns (the bag, the map image, the
    resolution)."""
    import os
    import subprocess

    import cv2

    from canopy_mcl.experiments.runner import prepare_scene
    from canopy_mcl.experiments.trajectories import Trajectory, plan
    from canopy_mcl.synthetic import DatasetRequest, write_dataset
    gt = write_dataset(DatasetRequest(out_dir=folder, seed=1, snapshots=2), progress=lambda s: None)
    map_img, trk = (os.path.join(folder, s["image"]) for s in gt["snapshots"])
    res = gt["resolution"]
    scene = prepare_scene(cv2.imread(map_img), cv2.imread(trk), res)
    from canopy_mcl.experiments.vehicles import drive
    full = drive(plan("narrow_passage", scene.geometry, scene.cost, res, seed=1), vehicle)
    route = os.path.join(folder, "route.csv")
    Trajectory("narrow_passage_start", full.poses[:int(seconds * full.rate)], full.rate).write_csv(route)
    flight = os.path.join(folder, "flight.bag")
    stream = (["--frame-rate", str(frame_rate)] if flight_profile is None
              else ["--camera", "perspective", "--flight", flight_profile])
    subprocess.run(["rosrun", "canopy_mcl", "record_flight", "--map-image", map_img, "--tracking-image", trk,
                    "--resolution", str(res), "--trajectory-csv", route, *stream,
                    "--out", flight], check=True, stdout=subprocess.DEVNULL, timeout=600)
    return flight, map_img, res
