"""Offline localization runs: a path, scans cast on a tracking mask, the C++ core's filter.

The per-step loop (scan, noise, filter) is the C++ core's simulateRun; this module sets it up
and holds the per-step results as arrays.
"""
from dataclasses import dataclass

import numpy as np

from canopy_mcl import _core

from canopy_mcl.localization import parameters



@dataclass
class RunResult:
    times: np.ndarray         # (N,) s from the start
    truth: np.ndarray         # (N, 3) world poses
    estimates: np.ndarray     # (N, 3) after the last filter update; NaN before the first
    covariances: np.ndarray   # (N, 3, 3) x, y, yaw; NaN before the first update
    particles: np.ndarray     # (N,)
    scan_valid: np.ndarray    # (N,) the vehicle was visible (not under a canopy)
    updated: np.ndarray       # (N,) a new estimate at this step (amcl: after resampling)
    # (N, 3) the pose a robot would use: the last estimate composed with the odometry since that
    # update (map -> odom -> base_link); NaN before the first update; None where not recorded
    poses: np.ndarray = None
    # (N,) the held estimate's confidence (localizer.h): a single hypothesis, and the heaviest
    # cluster's share of the weight; None where not recorded
    converged: np.ndarray = None
    cluster_weight: np.ndarray = None

    def errors(self):
        """Position error of the held estimate per step (the paper's; NaN before the first
        estimate), and the times."""
        return self.times, np.hypot(*(self.estimates[:, :2] - self.truth[:, :2]).T)

    def pose_errors(self):
        """Position error of the pose at every step (see `poses`), and the times."""
        return self.times, np.hypot(*(self.poses[:, :2] - self.truth[:, :2]).T)


CACHED_LOCALIZERS = 2   # per cache: one per instance of a scene


def localizer(map_image, resolution, params=None, seed=1, cache=None):
    """A Localizer on the map with the paper's parameters (parameters.preset("paper"), the
    parameter table's defaults) overridden by `params`, started with `seed`.
    With `cache` (a dict), one is built per map and parameter set, then restarted: building
    the likelihood field costs more than a short run."""
    p = parameters.preset("paper")
    p.update(params or {})
    if cache is None:
        p["seed"] = seed
        return _core.Localizer(map_image, resolution, p)
    key = (id(map_image), resolution, tuple(sorted(p.items())))
    if key not in cache:
        while len(cache) >= CACHED_LOCALIZERS:   # each holds a float field of the map's size
            cache.pop(next(iter(cache)))
        cache[key] = (map_image, _core.Localizer(map_image, resolution, p))
    loc = cache[key][1]
    loc.restart(seed)
    return loc


def run(map_image, scan_mask, resolution, poses, rate=30.0, params=None, seed=1,
        odometry=None, scan_sigma=0.0, cache=None, scan_valid=None, frames=None) -> RunResult:
    """Localize along `poses` ((N, 3) world x, y, yaw at `rate` Hz) with global initialisation.

    map_image: the map (paper encoding); scan_mask: mask in the same pixel frame (the tracking
    image, registered to the map) on which each step's scan is cast; odometry: (N, 3) odometry
    poses (default: the true poses, i.e. odometry without noise); scan_sigma: Gaussian range
    noise (m), seeded by `seed`; cache: see localizer(); scan_valid: the scan image's valid area
    (uint8, non-zero = valid; rays end at no-data), or None; frames: a camera's scans instead of
    the mask's, per step the ranges or None where no frame arrived (camera_flight.frame_scans).
    """
    poses = np.asarray(poses, float)
    odometry = poses if odometry is None else np.asarray(odometry, float)
    loc = localizer(map_image, resolution, params, seed, cache)
    r = loc.simulate(None if frames is not None else scan_mask, poses, odometry, resolution, scan_sigma, seed,
                     valid=None if frames is not None else scan_valid, frames=frames)
    return RunResult(times=np.arange(len(poses)) / rate, truth=poses, estimates=r.estimate,
                     covariances=r.covariance, particles=r.particles,
                     scan_valid=r.scan_valid, updated=r.updated, poses=r.pose,
                     converged=r.converged, cluster_weight=r.cluster_weight)
