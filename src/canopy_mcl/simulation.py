"""Offline localization runs: a path, scans cast on a tracking mask, the C++ core's filter.

The per-step work (scans, filter) is the C++ core; this module only loops and records.
"""
from dataclasses import dataclass, field
from typing import Callable, List, Optional

import numpy as np

from canopy_mcl import _core

PAPER_LOCALIZATION = {  # reference section 1, the paper's amcl.launch values
    "min_particles": 1000, "max_particles": 20000, "kld_err": 0.01, "kld_z": 0.99,
    "update_min_d": 0.2, "update_min_a": np.pi / 6, "resample_interval": 2,
    "recovery_alpha_slow": 0.001, "recovery_alpha_fast": 0.1,
    "laser_model_type": "likelihood_field", "laser_max_beams": 30, "laser_z_hit": 0.95,
    "laser_z_rand": 0.05, "laser_sigma_hit": 0.2, "laser_likelihood_max_dist": 2.0,
    "odom_alpha1": 0.05, "odom_alpha2": 0.05, "odom_alpha3": 0.10, "odom_alpha4": 0.05,
    "odom_alpha5": 0.03, "initial_heading_min": -0.087, "initial_heading_max": 0.087,
}


@dataclass
class Step:
    t: float
    truth: tuple
    estimate: Optional[tuple]      # (x, y, yaw) after the last filter update, None before it
    covariance: Optional[np.ndarray]
    particles: int
    scan_valid: bool
    updated: bool


@dataclass
class RunResult:
    steps: List[Step] = field(default_factory=list)

    def errors(self):
        """Position error per step (NaN before the first estimate), and the times."""
        t = np.array([s.t for s in self.steps])
        e = np.array([np.hypot(s.estimate[0] - s.truth[0], s.estimate[1] - s.truth[1])
                      if s.estimate is not None else np.nan for s in self.steps])
        return t, e


def world_to_pixel(x, y, resolution, height_px):
    """Map frame (y up, origin bottom-left) -> pixel coordinates with centres at integers."""
    return x / resolution - 0.5, height_px - y / resolution - 0.5


def run(map_image, scan_mask, resolution, poses, rate=30.0, params=None, seed=1,
        odometry=None, progress: Callable[[Step], None] = None) -> RunResult:
    """Localize along `poses` ((N, 3) world x, y, yaw at `rate` Hz) with global initialisation.

    map_image: the canopy map (paper encoding); scan_mask: canopy mask in the same pixel frame
    (the tracking image, registered to the map) on which each step's scan is cast; odometry:
    (N, 3) odometry poses (default: the true poses, i.e. odometry without noise).
    """
    p = dict(PAPER_LOCALIZATION)
    p.update(params or {})
    p["seed"] = seed
    loc = _core.Localizer(map_image, resolution, p)
    height = scan_mask.shape[0]
    odometry = poses if odometry is None else odometry
    result = RunResult()
    estimate = cov = None
    for k, (pose, odom) in enumerate(zip(poses, odometry)):
        u, v = world_to_pixel(pose[0], pose[1], resolution, height)
        scan = _core.virtual_scan(scan_mask, u, v, resolution)
        report = loc.update(tuple(odom), scan["ranges"], scan["angle_min"],
                            scan["angle_increment"], scan["range_max"])
        if report["updated"] or k == 0:
            e = loc.estimate()
            estimate, cov, particles = (e["x"], e["y"], e["yaw"]), e["covariance"], e["particles"]
        step = Step(t=k / rate, truth=tuple(pose), estimate=estimate if k or report["updated"] else None,
                    covariance=cov, particles=particles,
                    scan_valid=bool(np.any(~np.isnan(scan["ranges"]))), updated=report["updated"])
        result.steps.append(step)
        if progress:
            progress(step)
    return result


def settling_time(t, error, band=1.0):
    """First time the error enters the band (the paper's settling time), or None."""
    inside = np.nonzero(error < band)[0]
    return float(t[inside[0]]) if len(inside) else None
