"""One experiment of the paper's protocol (section III): an image pair, a trajectory, both
instances (canopies, trunks), N seeded repetitions, the metrics. Offline, as fast as the machine
allows; the per-step work (scans, filter) is the C++ core.

The Scene (experiments.scene) is what is derived once from the image pair; repetitions and
trajectories reuse it.
"""
import os
import re
import time
from dataclasses import asdict, dataclass

import numpy as np

from canopy_mcl import atomic

from canopy_mcl.experiments import metrics, noise as sensor_noise
from canopy_mcl.experiments.scene import INSTANCES, ExperimentError, Scene
from canopy_mcl.localization.simulation import RunResult, run


@dataclass
class RepetitionResult:
    instance: str
    repetition: int
    seed: int
    run: RunResult
    seconds: float                   # wall time

    def as_metrics_input(self):
        _, err = self.run.errors()
        pose_err = self.run.pose_errors()[1] if self.run.poses is not None else None
        converged = None if self.run.converged is None else np.asarray(self.run.converged, bool)
        return metrics.Repetition(times=self.run.times, errors=err,
                                  covariances=self.run.covariances[:, :2, :2],
                                  scan_valid=self.run.scan_valid, updated=np.asarray(self.run.updated, bool),
                                  pose_errors=pose_err, converged=converged)

    def write_csv(self, path):
        """Per step: time, truth, estimate (held between updates), covariance, particles, scan
        valid, error (of the held estimate), and, where known, the pose at every step and its
        error."""
        r = self.run
        _, err = r.errors()
        c = r.covariances
        cols = {"t": r.times, "true_x": r.truth[:, 0], "true_y": r.truth[:, 1],
                "est_x": r.estimates[:, 0], "est_y": r.estimates[:, 1], "est_yaw": r.estimates[:, 2],
                "cov_xx": c[:, 0, 0], "cov_xy": c[:, 0, 1], "cov_yy": c[:, 1, 1], "cov_yawyaw": c[:, 2, 2],
                "particles": r.particles, "scan_valid": r.scan_valid.astype(int),
                "updated": r.updated.astype(int), "error": err}
        if r.poses is not None:
            cols.update(pose_x=r.poses[:, 0], pose_y=r.poses[:, 1], pose_yaw=r.poses[:, 2],
                        pose_error=r.pose_errors()[1])
        if r.converged is not None:
            cols.update(converged=np.asarray(r.converged).astype(int), cluster_weight=r.cluster_weight)
        write_columns_csv(path, cols)


def write_columns_csv(path, columns):
    """A CSV of equal-length columns ({name: array}): floats to 9 significant digits (map
    coordinates of 100 m to 1 um, so that metrics recomputed from the CSV, as the report does, are
    those the run recorded), NaN as an empty field, integers and booleans as integers. What pandas'
    to_csv(float_format="%.9g", na_rep="") writes, in a third of its time (a campaign writes
    millions of rows); formatted by the core (std::to_chars): a 12312-step run's in 0.02 s,
    against 0.06-0.07 s formatted in Python."""
    from canopy_mcl import _core
    text = _core.format_columns_csv(list(columns), [np.ascontiguousarray(v) for v in columns.values()])
    with open(path, "wb") as f:
        f.write(text)


def read_repetition_csv(path, instance, repetition, seed=0) -> RepetitionResult:
    """A RepetitionResult back from its CSV (RepetitionResult.write_csv); the yaw covariance
    terms it does not keep come back as zeros."""
    import pandas as pd
    d = pd.read_csv(path)
    n = len(d)
    cov = np.zeros((n, 3, 3))
    cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 0] = d.cov_xx, d.cov_xy, d.cov_xy
    cov[:, 1, 1], cov[:, 2, 2] = d.cov_yy, d.cov_yawyaw
    cov[np.isnan(d.cov_xx.values)] = np.nan
    run = RunResult(times=d.t.values, truth=np.column_stack([d.true_x, d.true_y, np.zeros(n)]),
                    estimates=d[["est_x", "est_y", "est_yaw"]].values, covariances=cov,
                    particles=d.particles.values, scan_valid=d.scan_valid.values.astype(bool),
                    updated=d.updated.values.astype(bool),
                    poses=d[["pose_x", "pose_y", "pose_yaw"]].values if "pose_x" in d else None,
                    converged=d.converged.values.astype(bool) if "converged" in d else None,
                    cluster_weight=d.cluster_weight.values if "cluster_weight" in d else None)
    return RepetitionResult(instance=instance, repetition=repetition, seed=seed, run=run, seconds=0.0)


def run_repetition(scene: Scene, instance, trajectory, noise: sensor_noise.NoiseModel, seed,
                   params=None, frames=None) -> RepetitionResult:
    """One seeded repetition: global initialisation, the whole trajectory. The seed drives the
    filter and the noise alike. frames: the canopies' scans from a camera that flies
    (camera_flight.frame_scans), for the canopies instance."""
    if instance not in INSTANCES:
        raise ExperimentError(f"unknown instance '{instance}' (known: {', '.join(INSTANCES)})")
    odom = sensor_noise.odometry(trajectory.poses, noise, np.random.default_rng(seed))
    t0 = time.perf_counter()
    result = run(scene.maps[instance], scene.scan_masks[instance], scene.resolution, trajectory.poses,
                 rate=trajectory.rate, params=params, seed=seed, odometry=odom,
                 scan_sigma=noise.scan_sigma, cache=scene.localizers, scan_valid=scene.scan_valid,
                 frames=frames if instance == "canopies" else None)
    return RepetitionResult(instance=instance, repetition=0, seed=seed, run=result,
                            seconds=time.perf_counter() - t0)



def run_experiment(scene: Scene, trajectory, out_dir, instances=INSTANCES, repetitions=10,
                   noise=sensor_noise.NoiseModel(), seed=1, params=None, overwrite=False,
                   inputs=None, progress=print, georeference=None, frames=None):
    """All repetitions of both instances, offline; results written by write_experiment (with
    tracks.geojson when the map image's georeference is given). frames: the canopies' scans from
    a camera that flies (camera_flight.frame_scans; the trunks instance is the paper's reference
    and keeps its cast scans). Returns {instance: Metrics}."""
    check_out_dir(out_dir, overwrite)
    results = {}
    for instance in instances:
        reps = []
        for k in range(repetitions):
            r = run_repetition(scene, instance, trajectory, noise, seed + k, params, frames)
            r.repetition = k
            if progress:
                m = metrics.compute([r.as_metrics_input()])
                settle = f"in band after {m.settling_time:5.1f} s" if m.settling_time is not None \
                    else "never in band       "
                progress(f"  {instance:8s} {k + 1:2d}/{repetitions}: {settle}, in-band rate "
                         f"{m.in_band_rate:.2f}, final error {m.final_error:.2f} m "
                         f"({r.seconds:.1f} s, {trajectory.duration / r.seconds:.0f}x real time)")
            reps.append(r)
        results[instance] = reps
    return write_experiment(scene, trajectory, out_dir, results, noise, seed, params, overwrite, inputs,
                            georeference)


_RESULT_FILES = {"metrics.json", "error.png", "trajectory.csv", "trajectory.png", "experiment.json", "tracks.geojson"}
_REPETITION = re.compile(r"repetition_\d+\.csv")


def _earlier_results(out_dir):
    """Whether out_dir holds exactly what write_results writes (and nothing else): results of an
    earlier version, which wrote no marker."""
    for name in os.listdir(out_dir):
        path = os.path.join(out_dir, name)
        if os.path.islink(path):
            return False
        if name in INSTANCES and os.path.isdir(path):
            if not all(n == "metrics.json" or _REPETITION.fullmatch(n) for n in os.listdir(path)):
                return False
        elif name not in _RESULT_FILES or not os.path.isfile(path):
            return False
    return os.path.isfile(os.path.join(out_dir, "metrics.json"))


def check_out_dir(out_dir, overwrite):
    """ExperimentError or atomic.NotOurs when out_dir cannot take an experiment's results: it
    holds results and overwrite is off, or it holds what the tools did not write."""
    out_dir = os.path.abspath(out_dir)
    if os.path.isdir(out_dir) and os.listdir(out_dir) and not overwrite:
        raise ExperimentError(f"{out_dir} already holds results (use --overwrite to replace them)")
    if not atomic.ours(out_dir) and os.path.isdir(out_dir) and not os.path.islink(out_dir) and _earlier_results(out_dir):
        with open(os.path.join(out_dir, atomic.MARKER), "w") as f:   # an earlier version's results: ours
            f.write("results of an earlier version\n")
    atomic.require_ours(out_dir)   # --overwrite replaces only what the tools wrote


def write_experiment(scene: Scene, trajectory, out_dir, results, noise, seed, params=None,
                     overwrite=False, inputs=None, georeference=None):
    """The results of an experiment ({instance: [RepetitionResult]}, from the offline runner or
    the live ROS player) into out_dir, which appears only once complete (built in a sibling
    temporary folder, then renamed). Returns {instance: Metrics}."""
    def extra(work):
        from canopy_mcl.experiments.plots import plot_trajectory
        trajectory.write_csv(os.path.join(work, "trajectory.csv"))
        plot_trajectory(scene, trajectory, os.path.join(work, "trajectory.png"))
        repetitions = max((len(r) for r in results.values()), default=0)
        atomic.write_json(os.path.join(work, "experiment.json"), {
            "inputs": inputs or {}, "trajectory": {"name": trajectory.name, "duration_s": trajectory.duration,
                                                   "length_m": trajectory.length, "rate_hz": trajectory.rate,
                                                   "waypoints": trajectory.waypoints},
            "noise": asdict(noise), "seed": seed, "repetitions": repetitions,
            "registration": scene.registration, "params": params or {}})
    return write_results(out_dir, results, trajectory.name, overwrite, extra, georeference)


def write_results(out_dir, results, title="", overwrite=False, extra=None, georeference=None):
    """Per-repetition CSVs, metrics.json (per instance and together), error.png and, with a
    georeference (perception.georeference), tracks.geojson into out_dir, atomically: built in a
    sibling temporary folder (`extra(folder)` adds more), then renamed. Returns {instance: Metrics}."""
    out_dir = os.path.abspath(out_dir)
    check_out_dir(out_dir, overwrite)
    with atomic.folder(out_dir) as work:
        all_metrics = {}
        for instance, reps in results.items():
            os.makedirs(os.path.join(work, instance))
            for r in reps:
                r.write_csv(os.path.join(work, instance, f"repetition_{r.repetition:02d}.csv"))
            all_metrics[instance] = metrics.compute([r.as_metrics_input() for r in reps])
            atomic.write_json(os.path.join(work, instance, "metrics.json"), all_metrics[instance].as_dict())
        from canopy_mcl.experiments.plots import plot_errors
        plot_errors(results, os.path.join(work, "error.png"), title=title)
        if georeference is not None:
            from canopy_mcl.experiments.tracks import write_geojson
            write_geojson(os.path.join(work, "tracks.geojson"), results, georeference)
        if extra:
            extra(work)
        atomic.write_json(os.path.join(work, "metrics.json"), {k: v.as_dict() for k, v in all_metrics.items()})
    return all_metrics
