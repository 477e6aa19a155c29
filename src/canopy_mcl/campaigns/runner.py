"""A campaign: every run of a campaign config (campaign_config), in parallel on Dask, resumable.

Layout of the output folder:
  campaign.yaml                    the config, as given (a re-run must give the same)
  orchards/NAME/                   the synthetic orchards (synthesize_orchard's layout)
  scenes/PAIR/                     each pair prepared once for every worker: the maps and scan
                                   masks of both instances (scene.npz), the planned trajectories
                                   (trajectories.npz) and the geometry and registration
                                   (scene.json, written last); arrays and JSON, never pickles
  plans/KEY.npz                    the trajectories planned on one map image, shared by the pairs
                                   that have it as map (they depend on the map alone)
  frames/PAIR/TRAJECTORY.npz       camera: perspective: the scans of the flight's frames along the
                                   trajectory, rendered once for its repetitions
  runs/PAIR/TRAJECTORY/NOISE/INSTANCE/NN.csv   per step, as run_experiment's repetition_NN.csv
  runs/.../NN.json                 the run's summary; written last: its presence marks the run done
  failed/ID.json                   a run that failed (error, traceback or time limit); retried
                                   by the next invocation
Each run executes in a forked child of its worker: a crash (even in C++) or a run over the time
limit costs that run only; the child inherits the worker's cached scene and localizers.
"""
import fcntl
import json
import os
import shutil
import select
import signal
import time
import traceback
from contextlib import contextmanager
from dataclasses import asdict, dataclass

from canopy_mcl import atomic
from canopy_mcl.campaigns.config import Campaign, CampaignError, Run, load, runs

FAILED_DIR = "failed"
RUNS_DIR = "runs"
SCENES_DIR = "scenes"
PLANS_DIR = "plans"
FRAMES_DIR = "frames"


def inside(out_dir, *parts):
    """out_dir/parts..., refused (CampaignError) where a symlink in the campaign's folder leads
    out of it: the campaign reads and writes only in its own folder."""
    path = os.path.join(out_dir, *parts)
    root = os.path.realpath(out_dir)
    if os.path.commonpath([root, os.path.realpath(path)]) != root:
        raise CampaignError(f"{path} leads out of the campaign's folder {out_dir} (a symlink): nothing written there")
    return path


def run_path(out_dir, run: Run, ext):
    return inside(out_dir, RUNS_DIR, run.pair, run.trajectory, run.noise, run.instance, f"{run.repetition:02d}.{ext}")


def failure_path(out_dir, run: Run):
    return inside(out_dir, FAILED_DIR, run.id.replace("/", "__") + ".json")


def run_summary(out_dir, run: Run):
    """The run's summary JSON (written last: the run is done) or None: absent, or not a summary
    (cut short, hand-edited), which makes the run one to do again."""
    try:
        with open(run_path(out_dir, run, "json")) as f:
            summary = json.load(f)
    except (OSError, ValueError):
        return None
    steps = summary.get("steps") if isinstance(summary, dict) else None
    return summary if isinstance(steps, int) and not isinstance(steps, bool) and steps > 0 else None


def is_done(out_dir, run: Run):
    return run_summary(out_dir, run) is not None


def claim_folder(out, config_path):
    """Claims `out` for the campaign of `config_path`: out/campaign.yaml keeps its config, and a
    folder holding another campaign (compared as parsed, so comments and layout do not count) is
    refused, as is one that another run_campaign is using. Returns the claim (an open, locked
    file): keep it until the campaign ends. A folder that is not empty and holds no campaign is
    refused: the campaign writes only into folders it made."""
    kept = os.path.join(out, "campaign.yaml")
    if os.path.isdir(out) and os.listdir(out) and not os.path.isfile(kept):
        raise CampaignError(f"{out} is not empty and holds no campaign (no campaign.yaml): give an empty or "
                            "new --out")
    if os.path.lexists(out) and not os.path.isdir(out):
        raise CampaignError(f"{out} is not a folder: give an empty or new --out")
    os.makedirs(out, exist_ok=True)
    claim = open(os.path.join(out, ".lock"), "w")
    try:
        fcntl.flock(claim, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        claim.close()
        raise CampaignError(f"{out}: another run_campaign is running on it; wait for it to end or give "
                            "another --out") from None
    if os.path.exists(kept):
        info = os.path.join(out, "campaign.json")
        base = None
        if os.path.exists(info):
            with open(info) as f:
                base = json.load(f).get("base_dir")
        try:
            same = load(kept, base) == load(config_path)
        except CampaignError:   # the kept config no longer parses: not the same campaign
            same = False
        if not same:
            claim.close()
            raise CampaignError(f"{out} holds a campaign of another config ({kept}); give another "
                                "--out, or remove it to start over")
        return claim
    atomic.write_json(os.path.join(out, "campaign.json"), {   # where its relative paths start
        "config": os.path.abspath(config_path), "base_dir": os.path.dirname(os.path.abspath(config_path))})
    atomic.write(kept, lambda tmp: shutil.copyfile(config_path, tmp))
    return claim


# ---- Inputs: synthetic orchards and image pairs ----------------------------------------------

def prepare_orchards(c: Campaign, out_dir, progress=print):
    """Synthesize the campaign's orchards that are not there yet (each appears complete or not
    at all). Returns {pair name: (map image path, tracking image path, resolution)}."""
    from canopy_mcl.synthetic import DatasetRequest, OrchardSpec, write_dataset
    import yaml
    truth = {}
    for o in c.orchards:
        folder = inside(out_dir, "orchards", o.name)
        if not os.path.exists(os.path.join(folder, "ground_truth.yaml")):
            t0 = time.perf_counter()
            with atomic.folder(folder) as work:
                write_dataset(DatasetRequest(out_dir=work, seed=o.seed, snapshots=o.snapshots,
                                             spec=OrchardSpec(**o.spec)), progress=lambda _: None)
            progress(f"orchard {o.name}: {o.snapshots} snapshots synthesized in {time.perf_counter() - t0:.0f} s "
                     f"-> {folder}")
        with open(os.path.join(folder, "ground_truth.yaml")) as f:
            truth[o.name] = (folder, yaml.safe_load(f))
    pairs = {}
    for p in c.pairs:
        if p.orchard:
            folder, gt = truth[p.orchard]
            snaps = gt["snapshots"]
            pairs[p.name] = (os.path.join(folder, snaps[p.map]["image"]),
                             os.path.join(folder, snaps[p.tracking]["image"]), float(gt["resolution"]))
        else:
            pairs[p.name] = (p.map_image, p.tracking_image, p.resolution)
    return pairs


# ---- One run, in a worker ---------------------------------------------------------------------

_SCENES = {}        # per worker process: pair name -> (Scene, {trajectory name: Trajectory})
_CACHED_SCENES = 2


@dataclass(frozen=True)
class RunContext:
    """What a worker needs besides the Run: plain data, cheap to ship to a remote worker."""
    out_dir: str
    images: tuple            # map image, tracking image, resolution
    noise: dict              # NoiseModel fields
    params: dict
    scene_seed: int
    time_limit: float
    vehicle: str = "omni"    # how the robot drives the planned trajectories
    camera: dict = None      # camera perspective: the flight profile's fields (None: orthophoto crops)
    planes: tuple = (None, None)  # the camera front end's canopy_height and canopy_relief (None: defaults)
    registration: str = "auto"    # the pair's: auto, or none (the tracking image already aligned)
    tracking_light: str = "same"  # the pair's: same, or other (perception.evaluation.other_light)


def scene_dir(out_dir, pair):
    return inside(out_dir, SCENES_DIR, pair)


def prepare_pair(pair, ctx: RunContext, trajectory_names):
    """One Dask task per pair, before its runs: registration, masks, maps and the trajectories,
    saved for every worker to load (a worker used to redo ~20 s of this per pair). Returns
    (folder, None), or (None, message) when the pair cannot be prepared: its runs then fail with
    that message. Kept between invocations: a resumed campaign does not prepare again."""
    from canopy_mcl.perception.imagery import read_top_view
    from canopy_mcl.experiments.scene import SCENE_INDEX, prepare_scene
    from canopy_mcl.experiments.trajectories import save_trajectories
    folder = scene_dir(ctx.out_dir, pair)
    unrendered = [t for t in trajectory_names if ctx.camera and not os.path.exists(frames_path(ctx.out_dir, pair, t))]
    prepared = os.path.exists(os.path.join(folder, SCENE_INDEX))
    if prepared and not unrendered:
        return folder, None
    try:
        map_image, tracking_image, res = ctx.images
        map_view, tracking_view = read_top_view(map_image), read_top_view(tracking_image)
        tracking_bgr = tracking_view.bgr
        if ctx.tracking_light == "other":
            from canopy_mcl.perception.evaluation import other_light
            tracking_bgr = other_light(tracking_bgr, tracking_view.valid)
        scene = prepare_scene(map_view.bgr, tracking_bgr, res, ctx.registration, seed=ctx.scene_seed,
                              map_valid=map_view.valid, tracking_valid=tracking_view.valid)
        trajectories = planned_trajectories(ctx, scene, trajectory_names)
        if unrendered:   # each trajectory's frames kept as rendered: a resume renders the rest
            from canopy_mcl.experiments.camera_flight import FlightCamera, FlightProfile
            flight = FlightCamera(scene.tracking_aligned, scene.scan_masks["canopies"], scene.resolution,
                                  FlightProfile(**ctx.camera))
            for name in unrendered:
                _render_frames(ctx, flight, frames_path(ctx.out_dir, pair, name), trajectories[name])
        if prepared:
            return folder, None
        _adopt_earlier_format(folder)
        with atomic.folder(folder) as work:
            save_trajectories(os.path.join(work, "trajectories.npz"), trajectories)
            scene.save(work)   # its index last: its presence says prepared
    except Exception as e:
        return None, f"preparing the scene or trajectory: {type(e).__name__}: {e}"
    return folder, None


def _adopt_earlier_format(folder):
    """A pair prepared by an earlier version (its trajectories pickled, never read now) is the
    campaign's own: marked so, it is prepared again in its place."""
    if (not os.path.islink(folder) and os.path.isfile(os.path.join(folder, "scene.npz"))
            and os.path.isfile(os.path.join(folder, "trajectories.pkl"))):
        with open(os.path.join(folder, atomic.MARKER), "w") as f:
            f.write("an earlier version's prepared pair\n")


def frames_path(out_dir, pair, trajectory):
    return inside(out_dir, FRAMES_DIR, pair, trajectory + ".npz")


def _render_frames(ctx: RunContext, flight, path, trajectory):
    """The scans of `flight` (a camera_flight.FlightCamera over the pair's tracking image) along
    `trajectory`, as run_experiment --camera perspective makes them, into `path`: per step the
    ranges, and whether a frame arrived."""
    import numpy as np
    scans = flight.scans(trajectory.poses, trajectory.rate, *ctx.planes)
    beams = next(len(s) for s in scans if s is not None)
    ranges = np.full((len(scans), beams), np.nan, np.float32)
    arrived = np.array([s is not None for s in scans])
    for k, s in enumerate(scans):
        if s is not None:
            ranges[k] = s

    def writer(tmp):
        with open(tmp, "wb") as f:
            np.savez_compressed(f, ranges=ranges, arrived=arrived)
    atomic.write(path, writer)


def _load_frames(path, steps):
    """The scans _render_frames kept, as simulate's frames (None where no frame arrived)."""
    import numpy as np
    with np.load(path, allow_pickle=False) as z:
        ranges, arrived = z["ranges"], z["arrived"]
    if len(arrived) != steps:
        raise ValueError(f"{path}: frames for {len(arrived)} steps, the trajectory has {steps}")
    return [ranges[k] if arrived[k] else None for k in range(steps)]


def planned_trajectories(ctx: RunContext, scene, trajectory_names):
    """{name: Trajectory} on the scene's map. The plans depend on the map image alone (its
    canopies, rows and traversal cost), so the pairs that share a map image share them: planned
    once, kept in plans/ (planning is about 60 % of preparing a pair of the default campaign)."""
    import hashlib
    from canopy_mcl.experiments.trajectories import load_trajectories, save_trajectories
    planned = [os.path.abspath(ctx.images[0]), float(ctx.images[2]), ctx.scene_seed, sorted(trajectory_names)]
    if ctx.vehicle != "omni":   # the omni plans' keys as before: their folders resume
        planned.append(ctx.vehicle)
    key = hashlib.sha1(json.dumps(planned).encode()).hexdigest()[:16]
    path = inside(ctx.out_dir, PLANS_DIR, key + ".npz")
    if os.path.exists(path):
        return load_trajectories(path)
    trajectories = {name: scene.trajectory(name, ctx.vehicle, seed=ctx.scene_seed) for name in trajectory_names}

    atomic.write(path, lambda tmp: save_trajectories(tmp, trajectories))
    return trajectories


def load_prepared(pair, folder):
    """A prepared pair (prepare_pair's folder): (its Scene, {trajectory name: Trajectory}).
    Cached per worker. CampaignError names the folder that is not what prepare_pair wrote."""
    from canopy_mcl.experiments.scene import Scene
    from canopy_mcl.experiments.trajectories import load_trajectories
    if pair not in _SCENES:
        while len(_SCENES) >= _CACHED_SCENES:
            _SCENES.pop(next(iter(_SCENES)))
        try:
            scene = Scene.load(folder)
            trajectories = load_trajectories(os.path.join(folder, "trajectories.npz"))
        except (OSError, ValueError, KeyError, AttributeError) as e:   # GeometryError, TrajectoryError: ValueErrors
            raise CampaignError(f"{folder}: not a prepared pair ({type(e).__name__}: {e}); delete the folder to "
                                f"prepare it again") from None
        _SCENES[pair] = (scene, trajectories)
    return _SCENES[pair]


def _execute(run: Run, ctx: RunContext, scene, trajectory):
    """The run itself (in the forked child): one repetition, its files written atomically."""
    from canopy_mcl.experiments import metrics
    from canopy_mcl.experiments.runner import run_repetition
    from canopy_mcl.experiments.noise import NoiseModel
    frames = (_load_frames(frames_path(ctx.out_dir, run.pair, run.trajectory), len(trajectory.poses))
              if ctx.camera else None)
    r = run_repetition(scene, run.instance, trajectory, NoiseModel(**ctx.noise), run.seed, ctx.params, frames)
    r.repetition = run.repetition
    atomic.write(run_path(ctx.out_dir, run, "csv"), r.write_csv)
    m = metrics.compute([r.as_metrics_input()])
    atomic.write_json(run_path(ctx.out_dir, run, "json"), {
        "id": run.id, "seed": run.seed, "seconds": r.seconds, "duration_s": trajectory.duration,
        "steps": len(trajectory.poses), "metrics": m.as_dict()})


def _child(run, ctx, scene, trajectory):
    try:
        _execute(run, ctx, scene, trajectory)
    except BaseException as e:   # recorded for the campaign's failure list; the worker goes on
        atomic.write_json(failure_path(ctx.out_dir, run), {"id": run.id, "error": f"{type(e).__name__}: {e}",
                                                       "traceback": traceback.format_exc()})
        os._exit(1)
    os._exit(0)


def _wait(pid, limit):
    """The child's exit code (negative: the signal that killed it), or None once it has run
    over `limit` seconds (it is then killed). Woken by the child's exit (a pidfd) where Linux
    has them: polling every 20 ms left the worker's core idle 10 ms per run on average."""
    deadline = time.monotonic() + limit
    try:
        fd = os.pidfd_open(pid)
    except (AttributeError, OSError):   # before Linux 5.3: poll
        fd = None
    try:
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                return os.waitstatus_to_exitcode(status)
            left = deadline - time.monotonic()
            if left <= 0:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                return None
            if fd is not None:
                select.select([fd], [], [], left)
            else:
                time.sleep(min(0.02, left))
    finally:
        if fd is not None:
            os.close(fd)


def execute_run(run: Run, ctx: RunContext, prepared):
    """Run `run` with its time limit, on its pair as prepare_pair returned it; returns (run id,
    status, message): status 'done' or 'failed'. Never raises: a failure is recorded in failed/
    and reported."""
    t0 = time.perf_counter()
    failure = failure_path(ctx.out_dir, run)
    if os.path.exists(failure):
        os.remove(failure)
    folder, error = prepared
    if error:
        atomic.write_json(failure, {"id": run.id, "error": error})
        return run.id, "failed", error
    try:
        scene, trajectories = load_prepared(run.pair, folder)
        trajectory = trajectories[run.trajectory]
        from canopy_mcl.localization.simulation import localizer
        localizer(scene.maps[run.instance], scene.resolution, ctx.params, run.seed, scene.localizers)  # built once here
    except Exception as e:
        message = f"loading the prepared scene: {type(e).__name__}: {e}"
        atomic.write_json(failure, {"id": run.id, "error": message, "traceback": traceback.format_exc()})
        return run.id, "failed", message
    # What every run's child imports, imported once in the worker: a child importing pandas
    # itself spent 0.25 s of each run on it.
    import pandas  # noqa: F401
    from canopy_mcl.experiments import metrics  # noqa: F401
    # os.fork, not multiprocessing: Dask's worker processes are daemons, which may not have any.
    pid = os.fork()
    if pid == 0:
        _child(run, ctx, scene, trajectory)   # never returns
    exitcode = _wait(pid, ctx.time_limit)
    if exitcode is None and is_done(ctx.out_dir, run):
        # Its results were complete (written atomically, the summary last) and only the child's
        # exit ran past the limit: the run is done, not failed and done at once.
        return run.id, "done", f"{time.perf_counter() - t0:.1f} s"
    if exitcode is None:
        message = f"over the time limit of {ctx.time_limit:g} s: killed"
        atomic.write_json(failure, {"id": run.id, "error": message})
        return run.id, "failed", message
    if exitcode == 0 and is_done(ctx.out_dir, run):
        return run.id, "done", f"{time.perf_counter() - t0:.1f} s"
    if not os.path.exists(failure):   # killed by a signal (a crash): nothing written by the child
        message = (f"the run crashed (signal {-exitcode})" if exitcode < 0 else
                   f"the run died (exit status {exitcode})")
        atomic.write_json(failure, {"id": run.id, "error": message})
        return run.id, "failed", message
    with open(failure) as f:
        return run.id, "failed", json.load(f)["error"]


# ---- The campaign ------------------------------------------------------------------------------

@dataclass
class CampaignReport:
    total: int
    skipped: int                 # finished by an earlier invocation
    done: int
    failed: list                 # (run id, message)
    seconds: float


def contexts(c: Campaign, out_dir, pair_images):
    noise = {n.name: n.model for n in c.noise}
    return {(p.name, n): RunContext(os.path.abspath(out_dir), tuple(pair_images[p.name]), asdict(noise[n]),
                                    dict(c.params), c.seed, c.time_limit, c.vehicle,
                                    c.flight if c.camera == "perspective" else None,
                                    (c.canopy_height, c.canopy_relief), p.registration, p.tracking_light)
            for p in c.pairs for n in noise}


def run_campaign(c: Campaign, out_dir, client, progress=True, log=print) -> CampaignReport:
    """Every run of `c` not finished yet, on the Dask `client`; results into out_dir."""
    from distributed import as_completed
    t0 = time.perf_counter()
    pair_images = prepare_orchards(c, out_dir, log)
    ctxs = contexts(c, out_dir, pair_images)
    everything = runs(c)
    todo = [r for r in everything if not is_done(out_dir, r)]
    for r in everything:   # a failure record beside finished results is stale (an older failure)
        if is_done(out_dir, r) and os.path.exists(failure_path(out_dir, r)):
            os.remove(failure_path(out_dir, r))
    log(f"campaign {c.name}: {len(everything)} runs, {len(everything) - len(todo)} already done, "
        f"{len(todo)} to run on {_describe(client)}")
    # Each pair is prepared once, just before its first run in the order of the runs.
    prepared, trajectory_names = {}, list(c.trajectories)
    for i, r in enumerate(todo):
        if r.pair not in prepared:
            prepared[r.pair] = client.submit(prepare_pair, r.pair, ctxs[(r.pair, r.noise)], trajectory_names,
                                             key=f"prepare-{r.pair}", pure=False, priority=1 - 2 * i)
    futures = [client.submit(execute_run, r, ctxs[(r.pair, r.noise)], prepared[r.pair], key=f"run-{r.id}",
                             pure=False, priority=-2 * i) for i, r in enumerate(todo)]
    done, failed = 0, []
    bar = _bar(len(todo), progress)
    try:
        for future in as_completed(futures):
            run_id, status, message = future.result()
            if status == "done":
                done += 1
            else:
                failed.append((run_id, message))
                if bar is not None:
                    bar.write(f"failed: {run_id}: {message}")
            if bar is not None:
                bar.set_postfix_str(f"{len(failed)} failed", refresh=False)
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return CampaignReport(total=len(everything), skipped=len(everything) - len(todo), done=done,
                          failed=sorted(failed), seconds=time.perf_counter() - t0)


def _bar(total, progress):
    if not progress or total == 0:
        return None
    from tqdm import tqdm
    return tqdm(total=total, unit="run", smoothing=0.05, dynamic_ncols=True, mininterval=1.0)


def _describe(client):
    try:
        workers = client.scheduler_info()["workers"]
        threads = sum(w.get("nthreads", 1) for w in workers.values())
        return f"{len(workers)} Dask worker(s), {threads} thread(s) at {client.scheduler.address}"
    except Exception:   # an unusual scheduler: say what we can
        return f"Dask at {client.scheduler.address}"


@contextmanager
def local_client(workers=None):
    """A client of a LocalCluster, one single-threaded worker process per core (the filter is
    single threaded); the cluster is shut down on leaving."""
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=40) as cluster, Client(cluster) as client:
        yield client


def finished_results(c: Campaign, out_dir):
    """{run id: summary dict} of every finished run of the campaign."""
    out = {}
    for r in runs(c):
        path = run_path(out_dir, r, "json")
        if os.path.exists(path):
            with open(path) as f:
                out[r.id] = json.load(f)
    return out


def runs_per_minute(report: CampaignReport):
    ran = report.done + len(report.failed)
    return 60.0 * ran / report.seconds if report.seconds > 0 else float("nan")

