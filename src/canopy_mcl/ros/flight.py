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
