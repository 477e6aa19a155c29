"""The paper's metrics (section III.C), exactly as the original computed them (reference
section 1), over the repetitions of one experiment, plus the final and post-settling errors.

Per repetition the inputs are per-step arrays at the stream's rate: error (m; NaN before the
first estimate, the estimate held between filter updates, as the paper measured it), the error
of the pose a robot would use (the last estimate composed with the odometry since its update),
the (x, y) covariance block, and whether the scan was valid. The paper's metrics (settling,
in-band rate, convergence, variance) are of the held estimate; the error after settling is of
the pose at every step when it is known, and of the held estimate beside it.
"""
import warnings
from dataclasses import asdict, dataclass
from typing import List, Optional

import numpy as np

BAND = 1.0   # m, the paper's error band


@dataclass
class Repetition:
    times: np.ndarray           # (N,) s from the trajectory's start
    errors: np.ndarray          # (N,) m, NaN before the first estimate
    covariances: np.ndarray     # (N, 2, 2) m^2, NaN before the first estimate
    scan_valid: np.ndarray      # (N,) bool
    updated: Optional[np.ndarray] = None  # (N,) bool: a new estimate at this step (amcl publication rule)
    pose_errors: Optional[np.ndarray] = None  # (N,) m: the pose at every step; NaN before the first
    converged: Optional[np.ndarray] = None    # (N,) bool: the filter's confidence flag


@dataclass
class Metrics:
    repetitions: int
    convergence_rate: float             # converged repetitions / repetitions
    settling_time: Optional[float]      # s, mean first time in band over converged repetitions
    in_band_rate: float                 # mean fraction of time in band
    uncertainty: float                  # mean over repetitions of the time-mean Frobenius norm
    variance: float                     # m, time-mean of the across-repetition std of the error
    valid_scan_rate: float              # fraction of steps with a valid scan
    final_error: float                  # m, mean over repetitions of the last step's error
    error_after_settling: Optional[float]  # m, mean over converged repetitions of the mean error
                                           # from the settling time on: of the pose at every step
                                           # where known (what a robot uses), else of the held
                                           # estimate
    error_at_updates: Optional[float] = None  # m, the same at the update steps only: the
                                           # filter's own accuracy, without the drift of the
                                           # held estimate between updates (0.2 m apart)
    held_error_after_settling: Optional[float] = None  # m, the same of the held estimate (the
                                           # paper's figure)
    # The confidence flag, over all steps of all repetitions (None where not recorded):
    trusted_in_band: Optional[float] = None    # of the steps flagged converged, the fraction whose
                                           # pose (as a robot uses it) is within the band
    flagged_after_settling: Optional[float] = None  # of the steps after settling, the fraction
                                           # flagged converged
    band: float = BAND

    def as_dict(self):
        return asdict(self)


def first_in_band(times, errors, band=BAND):
    inside = np.nonzero(errors < band)[0]   # NaN compares False: no estimate is out of band
    return float(times[inside[0]]) if len(inside) else None


def compute(reps: List[Repetition], band=BAND) -> Metrics:
    if not reps:
        raise ValueError("metrics of no repetitions")
    settle, in_band, unc, final, after, held_after, at_updates = [], [], [], [], [], [], []
    trusted, trusted_ok, settled_steps, settled_flagged = 0, 0, 0, 0
    for r in reps:
        t0 = first_in_band(r.times, r.errors, band)
        in_band.append(float(np.mean(r.errors < band)))
        if r.converged is not None:
            robot = r.pose_errors if r.pose_errors is not None else r.errors
            trusted += int(np.count_nonzero(r.converged))
            trusted_ok += int(np.count_nonzero(r.converged & (robot < band)))
        norms = np.sqrt(np.nansum(r.covariances ** 2, axis=(1, 2)))
        have = ~np.isnan(r.covariances[:, 0, 0])
        unc.append(float(norms[have].mean()) if have.any() else np.nan)
        final.append(float(r.errors[-1]))
        if t0 is not None:
            settle.append(t0)
            held_after.append(float(np.nanmean(r.errors[r.times >= t0])))
            robot = r.pose_errors if r.pose_errors is not None else r.errors
            after.append(float(np.nanmean(robot[r.times >= t0])))
            if r.converged is not None:
                settled_steps += int(np.count_nonzero(r.times >= t0))
                settled_flagged += int(np.count_nonzero(r.converged & (r.times >= t0)))
            if r.updated is not None and np.any(r.updated & (r.times >= t0)):
                at_updates.append(float(np.nanmean(r.errors[r.updated & (r.times >= t0)])))
    n = min(len(r.errors) for r in reps)   # repetitions share the trajectory: same length
    stack = np.vstack([r.errors[:n] for r in reps])
    with warnings.catch_warnings():   # steps before any estimate: all NaN, no spread
        warnings.simplefilter("ignore", RuntimeWarning)
        spread = np.nanstd(stack, axis=0) if len(reps) > 1 else np.zeros(n)
    valid = np.concatenate([r.scan_valid for r in reps])
    return Metrics(
        repetitions=len(reps),
        convergence_rate=len(settle) / len(reps),
        settling_time=float(np.mean(settle)) if settle else None,
        in_band_rate=float(np.mean(in_band)),
        uncertainty=float(np.nanmean(unc)) if not np.all(np.isnan(unc)) else float("nan"),
        variance=float(np.nanmean(spread)) if np.any(~np.isnan(spread)) else float("nan"),
        valid_scan_rate=float(np.mean(valid)),
        final_error=float(np.nanmean(final)) if not np.all(np.isnan(final)) else float("nan"),
        error_after_settling=float(np.mean(after)) if after else None,
        error_at_updates=float(np.mean(at_updates)) if at_updates else None,
        held_error_after_settling=float(np.mean(held_after)) if held_after else None,
        trusted_in_band=trusted_ok / trusted if trusted else None,
        flagged_after_settling=settled_flagged / settled_steps if settled_steps else None,
        band=band)


# The metrics as the tables show them: label, Metrics field, format (run_experiment's table,
# the campaign report's, bag_metrics').
TABLE_METRICS = [("convergence rate", "convergence_rate", "{:.2f}"), ("in-band rate", "in_band_rate", "{:.2f}"),
                 ("settling time (s)", "settling_time", "{:.1f}"), ("uncertainty (m^2)", "uncertainty", "{:.2f}"),
                 ("variance (m)", "variance", "{:.3f}"), ("valid-scan rate", "valid_scan_rate", "{:.2f}"),
                 ("error after settling (m)", "error_after_settling", "{:.3f}"),
                 ("  held estimate, as the paper (m)", "held_error_after_settling", "{:.3f}"),
                 ("  at filter updates (m)", "error_at_updates", "{:.3f}"),
                 ("final error (m)", "final_error", "{:.3f}"),
                 ("flagged converged: in band", "trusted_in_band", "{:.3f}"),
                 ("flagged converged after settling", "flagged_after_settling", "{:.2f}")]


def format_value(m, key, fmt):
    """One metric of a Metrics (or None) as a table cell; '-' when there is none."""
    if m is None:
        return "-"
    v = getattr(m, key)
    return "-" if v is None or (isinstance(v, float) and np.isnan(v)) else fmt.format(v)


def format_table(results):
    """An experiment's Markdown table: a row per metric, a column per instance."""
    names = list(results)
    lines = ["| metric | " + " | ".join(names) + " |", "| --- |" + " --- |" * len(names)]
    for label, key, fmt in TABLE_METRICS:
        lines.append(f"| {label} | " + " | ".join(format_value(results[n], key, fmt) for n in names) + " |")
    return "\n".join(lines)
