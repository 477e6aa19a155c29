"""A drive down one free column of a map image, with scans cast on the map image itself.

This is the protocol on which canopy_mcl was compared with ROS amcl (noetic, driven through the
same harness; docs/localization.md): the robot drives the image column with the most free pixels
from `margin_px` below the top to `margin_px` above the bottom in steps of `step_px` at `rate`
Hz, heading 0, with exact odometry; each step's scan has `beams` beams from -pi in steps of
2 pi / beams, cast on the map image from `range_min_px` to `range_max` metres, a ray stopping at
the first non-zero pixel; the filter starts with global localization. It needs no tracking
image, so it runs on any map_server map, such as the real CearLab canopy map.
"""
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from canopy_mcl import _core

from canopy_mcl.experiments import metrics
from canopy_mcl.localization import simulation


@dataclass
class Drive:
    poses: np.ndarray    # (N, 3) map x, y, yaw per step
    ranges: np.ndarray   # (N, beams) float32, m; inf where nothing is within range_max
    angle_min: float
    angle_increment: float
    range_max: float
    rate: float          # Hz

    @property
    def times(self):
        return np.arange(len(self.poses)) / self.rate


def freest_column(map_image):
    """The image column with the most free (zero) pixels; the leftmost of equals."""
    return int(np.argmax(np.count_nonzero(map_image == 0, axis=0)))


def cast(map_image, resolution, pose, beams=360, range_min_px=3.0, range_max=6.5, step_px=0.25):
    """One scan at a map pose (x, y, yaw; map frame y-up, origin at the bottom-left corner):
    per beam the distance to the first non-zero pixel, inf when none is within range_max or the
    ray leaves the image first."""
    h, w = map_image.shape
    u = pose[0] / resolution - 0.5
    v = h - pose[1] / resolution - 0.5
    angles = pose[2] - np.pi + np.arange(beams) * (2 * np.pi / beams)
    radii = np.arange(range_min_px, range_max / resolution + 1e-9, step_px)
    cols = np.floor(u + np.outer(np.cos(angles), radii) + 0.5).astype(int)   # the pixel a sample is in
    rows = np.floor(v - np.outer(np.sin(angles), radii) + 0.5).astype(int)
    inside = (cols >= 0) & (cols < w) & (rows >= 0) & (rows < h)
    hit = np.zeros(cols.shape, bool)
    hit[inside] = map_image[rows[inside], cols[inside]] != 0
    # A ray that leaves the image before any hit sees nothing.
    left = np.cumsum(~inside, axis=1) > 0
    hit &= ~left
    first = np.argmax(hit, axis=1)
    ranges = np.where(hit.any(axis=1), radii[first] * resolution, np.inf)
    return ranges.astype(np.float32)


def column_drive(map_image, resolution, column=None, margin_px=20, step_px=2, rate=30.0,
                 heading=0.0, beams=360, range_min_px=3.0, range_max=6.5) -> Drive:
    """The protocol's drive and its scans (see the module's docstring)."""
    map_image = np.asarray(map_image)
    h = map_image.shape[0]
    column = freest_column(map_image) if column is None else column
    rows = np.arange(margin_px, h - margin_px + 1, step_px)
    poses = np.column_stack([np.full(len(rows), (column + 0.5) * resolution),
                             (h - rows - 0.5) * resolution, np.full(len(rows), heading)])
    ranges = np.vstack([cast(map_image, resolution, p, beams, range_min_px, range_max) for p in poses])
    return Drive(poses, ranges, -np.pi, 2 * np.pi / beams, range_max, rate)


@dataclass
class DriveRun:
    times: np.ndarray       # (N,) s
    errors: np.ndarray      # (N,) m, the estimate held between updates; NaN before the first
    pose_errors: np.ndarray  # (N,) m, the pose at every step (estimate + odometry since)
    updated: np.ndarray     # (N,) bool: a new estimate at this step (amcl publication rule)
    converged: np.ndarray   # (N,) bool, the filter's confidence flag (held)
    update_seconds: np.ndarray  # CPU time of each filter update (wall time of the call), s

    def repetition(self):
        n = len(self.times)
        return metrics.Repetition(times=self.times, errors=self.errors,
                                  covariances=np.full((n, 2, 2), np.nan), scan_valid=np.ones(n, bool),
                                  updated=self.updated, pose_errors=self.pose_errors,
                                  converged=self.converged)


def run(localizer, drive: Drive) -> DriveRun:
    """One run of a localizer (as built or restarted: global localization) along the drive,
    odometry = the true poses."""
    n = len(drive.poses)
    est = np.full((n, 3), np.nan)
    updated = np.zeros(n, bool)
    converged = np.zeros(n, bool)
    seconds = []
    flag = False
    for i, p in enumerate(drive.poses):
        r = localizer.update(tuple(p), drive.ranges[i], drive.angle_min, drive.angle_increment,
                             drive.range_max)
        if r.updated:
            seconds.append(r.seconds)
        if r.publish:   # amcl's rule (UpdateReport::publish): held and composed between
            e = localizer.estimate()
            est[i] = (e.x, e.y, e.yaw)
            updated[i] = True
            flag = e.converged
        elif i:
            est[i] = est[i - 1]
        converged[i] = flag
    poses = _core.poses_at_every_step(est, updated, drive.poses)
    truth = drive.poses[:, :2]
    return DriveRun(drive.times, np.hypot(*(est[:, :2] - truth).T), np.hypot(*(poses[:, :2] - truth).T),
                    updated, converged, np.asarray(seconds))


@dataclass
class SeedResult:
    seed: int
    converged: bool
    settling: float          # s, first time in band (NaN when never)
    in_band: float
    error_after_settling: float       # m, pose at every step, from the settling time on
    held_error_after_settling: float  # m, the held estimate, likewise
    error_at_updates: float  # m, the estimate at the updates from the settling time on (the
                             # error of each published pose at its own stamp, as amcl_pose)
    final_error: float       # m, the held estimate at the last step
    ms_per_update: float     # mean over the run's updates
    run: Optional[DriveRun] = field(default=None, repr=False)   # the per-step results


def seeds(map_image, resolution, drive: Drive, params=None, seed_list=range(1, 11), progress=None):
    """The drive once per seed (one localizer, restarted per seed): a SeedResult each."""
    cache = {}
    out = []
    for s in seed_list:
        loc = simulation.localizer(map_image, resolution, params, seed=s, cache=cache)
        r = run(loc, drive)
        t0 = metrics.first_in_band(r.times, r.errors)
        after = r.times >= t0 if t0 is not None else np.zeros(len(r.times), bool)
        out.append(SeedResult(
            seed=s, converged=t0 is not None, settling=t0 if t0 is not None else float("nan"),
            in_band=float(np.mean(r.errors < metrics.BAND)),
            error_after_settling=float(np.nanmean(r.pose_errors[after])) if after.any() else float("nan"),
            held_error_after_settling=float(np.nanmean(r.errors[after])) if after.any() else float("nan"),
            error_at_updates=float(np.nanmean(r.errors[after & r.updated])) if (after & r.updated).any() else float("nan"),
            final_error=float(r.errors[-1]), ms_per_update=1e3 * float(np.mean(r.update_seconds)), run=r))
        if progress:
            progress(out[-1])
    return out


def summary(results):
    """The protocol's table row: converged count, median settling, mean in-band, mean errors
    after settling (pose at every step, held, at the updates), mean final error, mean ms per
    update."""
    conv = [r for r in results if r.converged]
    return {
        "seeds": len(results), "converged": len(conv),
        "settling_median": float(np.median([r.settling for r in conv])) if conv else float("nan"),
        "in_band": float(np.mean([r.in_band for r in results])),
        "error_after_settling": float(np.mean([r.error_after_settling for r in conv])) if conv else float("nan"),
        "held_error_after_settling": float(np.mean([r.held_error_after_settling for r in conv])) if conv else float("nan"),
        "error_at_updates": float(np.mean([r.error_at_updates for r in conv])) if conv else float("nan"),
        "final_error": float(np.mean([r.final_error for r in results])),
        "ms_per_update": float(np.mean([r.ms_per_update for r in results])),
    }
