"""run_campaign and report on small campaigns: a local Dask cluster, resuming after the
campaign is killed mid-way, failed runs recorded and retried, the tables and figures."""
import json
import os
import signal
import subprocess
import time

import cv2
import numpy as np
import pytest
import yaml

from canopy_mcl.campaigns.runner import run_path
from canopy_mcl.campaigns.config import load, runs
from canopy_mcl.experiments.runner import read_repetition_csv
from canopy_mcl.experiments import metrics

SCRIPTS = os.path.join(os.path.dirname(__file__), "..", "..", "scripts")
SMALL_ORCHARD = {"name": "a", "seed": 3, "snapshots": 2, "spec": {"rows": 4, "trees_per_row": 6}}


def config(tmp_path, name="c.yaml", **over):
    d = {"name": "small", "orchards": [SMALL_ORCHARD], "pairs": [{"orchard": "a", "map": 0, "tracking": 1}],
         "trajectories": ["wide_passage"], "repetitions": 2, "time_limit": 300}
    d.update(over)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(d))
    return path


def tool(name, *args, timeout=900):
    return subprocess.run(["/usr/bin/python3", os.path.join(SCRIPTS, name), *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def test_a_campaign_on_a_local_dask_cluster_and_its_report(tmp_path):
    cfg, out = config(tmp_path), tmp_path / "out"
    p = tool("run_campaign", cfg, "--out", out, "--workers", 2)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "2 Dask worker(s)" in p.stdout and "4 runs done, 0 failed, 0 done before, of 4" in p.stdout
    assert "runs per minute" in p.stdout
    c = load(str(cfg))
    for r in runs(c):
        summary = json.loads(open(run_path(str(out), r, "json")).read())
        # the per-step CSV gives back the metrics the run recorded (report computes from it)
        back = metrics.compute([read_repetition_csv(run_path(str(out), r, "csv"), r.instance, 0).as_metrics_input()])
        for key in ("in_band_rate", "settling_time", "uncertainty", "error_at_updates"):
            assert back.as_dict()[key] == pytest.approx(summary["metrics"][key], rel=1e-4, abs=1e-6), key
    assert json.loads(open(run_path(str(out), runs(c)[0], "json")).read())["metrics"]["convergence_rate"] == 1.0
    again = tool("run_campaign", cfg, "--out", out, "--workers", 1)   # nothing left to do
    assert again.returncode == 0 and "0 runs done, 0 failed, 4 done before" in again.stdout

    rep = tool("report", out)
    assert rep.returncode == 0, rep.stderr
    assert "| a_0-1 / wide_passage | 1.00 |" in rep.stdout and "convergence rate trunks" in rep.stdout
    # each experiment in both of its noise setting's tables, neither wider than a screen's worth
    rows = [line for line in rep.stdout.splitlines() if line.startswith("| a_0-1 / wide_passage |")]
    assert len(rows) == 2 and all(row.count("|") - 1 <= 13 for row in rows), rows
    assert "error after settling (m) canopies" in rep.stdout
    # a run's CSV cut by hand is named, not averaged; a summary cut short makes its run one to redo
    csv_path = run_path(str(out), runs(c)[0], "csv")
    lines = open(csv_path).read().splitlines(keepends=True)
    open(csv_path, "w").write("".join(lines[: len(lines) // 2]))
    rep = tool("report", out)
    assert rep.returncode == 2 and "1 finished run(s) do not hold the steps they ran" in rep.stderr, rep.stderr
    assert csv_path in rep.stderr and "Traceback" not in rep.stderr
    json_path = run_path(str(out), runs(c)[0], "json")
    open(json_path, "w").write(open(json_path).read()[:20])
    again = tool("run_campaign", cfg, "--out", out, "--workers", 1)
    assert again.returncode == 0 and "1 runs done, 0 failed, 3 done before" in again.stdout, again.stdout
    assert tool("report", out).returncode == 0
    assert (out / "report" / "tables.md").exists() and (out / "report" / "experiments.csv").exists()
    assert cv2.imread(str(out / "report" / "figures" / "a_0-1__wide_passage__none.png")) is not None
    other = config(tmp_path, "other.yaml", repetitions=3)
    refused = tool("run_campaign", other, "--out", out)
    assert refused.returncode == 2 and "holds a campaign of another config" in refused.stderr


def test_a_killed_campaign_resumes_and_loses_only_the_runs_in_flight(tmp_path):
    cfg, out = config(tmp_path, repetitions=6, instances=["canopies"]), tmp_path / "out"
    proc = subprocess.Popen(["/usr/bin/python3", os.path.join(SCRIPTS, "run_campaign"), str(cfg), "--out", str(out),
                             "--workers", "1", "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            start_new_session=True)
    c = load(str(cfg))
    deadline = time.time() + 300
    while sum(os.path.exists(run_path(str(out), r, "json")) for r in runs(c)) < 2:
        assert time.time() < deadline and proc.poll() is None, proc.stdout.read().decode()[-2000:]
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)   # the whole campaign, workers and all, mid-way
    proc.wait()
    time.sleep(1.0)
    finished = {r.id: os.path.getmtime(run_path(str(out), r, "json")) for r in runs(c)
                if os.path.exists(run_path(str(out), r, "json"))}
    assert 2 <= len(finished) < 6
    prepared = out / "scenes" / "a_0-1" / "scene.json"   # the pair, prepared once for all runs
    prepared_at = os.path.getmtime(prepared)
    p = tool("run_campaign", cfg, "--out", out, "--workers", 1, "--no-progress")
    assert p.returncode == 0, p.stdout + p.stderr
    assert f"{len(finished)} already done, {6 - len(finished)} to run" in p.stdout
    for r in runs(c):
        assert os.path.exists(run_path(str(out), r, "json")) and os.path.exists(run_path(str(out), r, "csv"))
    assert os.path.getmtime(prepared) == prepared_at   # and not prepared again
    for run_id, mtime in finished.items():   # the finished ones were not run again
        r = next(r for r in runs(c) if r.id == run_id)
        assert os.path.getmtime(run_path(str(out), r, "json")) == mtime
    assert not [f for _, _, files in os.walk(out / "runs") for f in files if ".part" in f]


def test_a_camera_campaign_renders_each_flight_once_for_its_repetitions(tmp_path):
    small_flight = {"width_px": 640, "height_px": 360, "frame_rate_hz": 5.0}
    cfg = config(tmp_path, instances=["canopies"], camera="perspective", flight=small_flight, heading="full",
                 vehicle="diff")
    out = tmp_path / "out"
    p = tool("run_campaign", cfg, "--out", out, "--workers", 2, "--no-progress")
    assert p.returncode == 0, p.stdout + p.stderr
    frames = out / "frames" / "a_0-1" / "wide_passage.npz"
    with np.load(frames) as z:
        arrived, ranges = z["arrived"], z["ranges"]
    c = load(str(cfg))
    steps = json.loads(open(run_path(str(out), runs(c)[0], "json")).read())["steps"]
    # a frame every sixth step of the 30 Hz trajectory (5 Hz), less the dropped ones, each scanned
    assert len(arrived) == steps and 0.9 * steps / 6 < arrived.sum() <= steps / 6 + 1
    assert np.isfinite(ranges[arrived]).any(axis=1).mean() > 0.8
    for r in runs(c):
        m = json.loads(open(run_path(str(out), r, "json")).read())["metrics"]
        assert m["convergence_rate"] == 1.0 and m["error_after_settling"] < 0.5, (r.id, m)
    rendered_at = os.path.getmtime(frames)
    more = config(tmp_path, instances=["canopies"], camera="perspective", flight=small_flight, heading="full",
                  vehicle="diff", repetitions=3)
    (out / "campaign.yaml").write_text(more.read_text())   # the kept config edited: one repetition more
    p = tool("run_campaign", more, "--out", out, "--workers", 1, "--no-progress")
    assert p.returncode == 0 and "2 already done, 1 to run" in p.stdout, p.stdout + p.stderr
    assert os.path.getmtime(frames) == rendered_at   # not rendered again


def test_pairs_that_share_a_map_share_its_planned_trajectories(tmp_path):
    from canopy_mcl.experiments.trajectories import load_trajectories
    orchard = dict(SMALL_ORCHARD, snapshots=3)
    cfg = config(tmp_path, orchards=[orchard], pairs=[{"orchard": "a", "map": 0, "tracking": 1},
                                                      {"orchard": "a", "map": 0, "tracking": 2}],
                 repetitions=1, instances=["canopies"])
    out = tmp_path / "out"
    p = tool("run_campaign", cfg, "--out", out, "--workers", 1, "--no-progress")
    assert p.returncode == 0, p.stdout + p.stderr
    assert len(os.listdir(out / "plans")) == 1   # planned once, on the map both pairs have
    first, second = (load_trajectories(out / "scenes" / pair / "trajectories.npz") for pair in ("a_0-1", "a_0-2"))
    assert np.array_equal(first["wide_passage"].poses, second["wide_passage"].poses)


def test_failed_runs_are_recorded_listed_and_retried(tmp_path):
    noise = tmp_path / "noise.png"
    rng = np.random.default_rng(0)
    cv2.imwrite(str(noise), cv2.GaussianBlur(rng.integers(0, 255, (900, 900, 3), dtype=np.uint8), (0, 0), 2))
    # an orchard whose s patrol keeps the trunk reference busy well over the 1 s limit (2-3 s on
    # a quiet machine; the small orchard's took 0.9-1.1 s, and a fast machine finished it in time)
    long_rows = {**SMALL_ORCHARD, "spec": {"rows": 8, "trees_per_row": 16}}
    cfg = config(tmp_path, orchards=[long_rows],
                 pairs=[{"orchard": "a", "map": 0, "tracking": 1},
                        {"name": "unregistrable", "map_image": "noise.png", "tracking_image": "noise.png",
                         "resolution": 0.026}],
                 trajectories=["s_patrol"], repetitions=1, time_limit=1)
    out = tmp_path / "out"
    p = tool("run_campaign", cfg, "--out", out, "--workers", 2, "--no-progress")
    assert p.returncode == 1, p.stdout + p.stderr
    # the pair that cannot be prepared: both runs fail with the reason; the trunks run of the good
    # pair outlasts the 1 s limit and is killed; the campaign still finishes the rest
    assert "failed: unregistrable/s_patrol/none/canopies/00: preparing the scene" in p.stdout
    assert "failed: a_0-1/s_patrol/none/trunks/00: over the time limit of 1 s: killed" in p.stdout
    failed_files = sorted(os.listdir(out / "failed"))
    assert len(failed_files) >= 3
    again = tool("run_campaign", cfg, "--out", out, "--workers", 1, "--no-progress")
    assert again.returncode == 1
    done_before = 4 - len(failed_files)
    assert f"{done_before} already done, {len(failed_files)} to run" in again.stdout   # only the failed ones
    rep = tool("report", out, "--no-figures")
    assert rep.returncode == 0 and "run(s) failed" in rep.stdout


def test_bad_configs_and_schedulers_are_refused_before_anything_runs(tmp_path):
    bad = config(tmp_path, trajectories=["zigzag"])
    p = tool("run_campaign", bad, "--out", tmp_path / "out")
    assert p.returncode == 2 and "trajectories[0]: unknown trajectory 'zigzag'" in p.stderr
    assert not (tmp_path / "out").exists()
    p = tool("run_campaign", config(tmp_path), "--out", tmp_path / "out2", "--scheduler", "tcp://127.0.0.1:9")
    assert p.returncode == 2 and "cannot connect" in p.stderr
    p = tool("report", tmp_path)
    assert p.returncode == 2 and "not a campaign folder" in p.stderr


class _Planted:   # what a crafted pickle holds: loading it would run a command
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_a_resumed_campaign_runs_no_code_from_its_folder(tmp_path):
    import pickle
    cfg, out = config(tmp_path, repetitions=1, instances=["canopies"]), tmp_path / "out"
    p = tool("run_campaign", cfg, "--out", out, "--workers", 1, "--no-progress")
    assert p.returncode == 0, p.stdout + p.stderr
    marker = tmp_path / "code_ran"
    scene = out / "scenes" / "a_0-1"
    # pickles where earlier versions kept the trajectories, and a trajectories file that holds one
    for path in (scene / "trajectories.pkl", *[(out / "plans" / n).with_suffix(".pkl") for n in os.listdir(out / "plans")]):
        path.write_bytes(pickle.dumps(_Planted(marker)))
    np.savez(scene / "trajectories.npz", index=np.array([_Planted(marker)], dtype=object))
    for f in (out / "runs").rglob("*.json"):
        f.unlink()   # the run to do again, from the tampered folder
    p = tool("run_campaign", cfg, "--out", out, "--workers", 1, "--no-progress")
    assert not marker.exists()
    assert p.returncode != 0 and "0 runs done, 1 failed" in p.stdout, p.stdout + p.stderr
    failure = json.loads(next((out / "failed").glob("*.json")).read_text())["error"]
    assert "a_0-1: not a prepared pair" in failure and "delete the folder to prepare it again" in failure, failure
    assert not marker.exists()
