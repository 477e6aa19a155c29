"""run_demo: the project's main job on its own default data (what `make demo` runs).

Synthesizes the default orchard, builds the canopy map of the first snapshot (the map image),
casts one virtual canopy scan on the second snapshot (the tracking image) at an aisle point,
drawn as a picture, localizes along an aisle offline, and runs one experiment (both instances,
the wide passage, 3 repetitions) through the live ROS path: experiment.launch on a roscore of
its own (a free port, so that a roscore already running is left alone), and ends with a small
campaign (config/campaign_demo.yaml) on a local Dask cluster and its report.
"""
import json
import os
import socket
import subprocess
import sys
import time
from types import SimpleNamespace

import cv2
import numpy as np

from canopy_mcl import _core
from canopy_mcl.cli.common import tool_parser
from canopy_mcl.perception.drawing import draw_scan
from canopy_mcl.perception.evaluation import mask_iou
from canopy_mcl.synthetic import DatasetRequest, aisle_poses, write_dataset


def localization_demo(gt, orchard_dir, res, out):
    """Step 4: the experiments' scene preparation (registration, masks, maps) on the first two
    snapshots, and one offline run along the middle aisle from a global start."""
    from canopy_mcl.experiments.metrics import first_in_band
    from canopy_mcl.experiments.scene import prepare_scene
    from canopy_mcl.localization.simulation import run
    from canopy_mcl.perception.evaluation import transform_offsets
    snap1 = gt["snapshots"][1]
    img0 = cv2.imread(os.path.join(orchard_dir, gt["snapshots"][0]["image"]))
    img1 = cv2.imread(os.path.join(orchard_dir, snap1["image"]))
    scene = prepare_scene(img0, img1, res)
    reg = scene.registration
    off = transform_offsets(np.array(reg["transform"]), snap1["to_first"], snap1["trunks_px"])
    # checked against the ground-truth transform
    print(f"registration of snapshot_01 to snapshot_00: {reg['inliers']} inliers, residual "
          f"{reg['residual_px']:.2f} px; trunks within {off.max():.2f} px of the ground truth")
    poses = aisle_poses(gt)
    t0 = time.perf_counter()
    result = run(scene.maps["canopies"], scene.scan_masks["canopies"], res, poses, scan_valid=scene.scan_valid)
    elapsed = time.perf_counter() - t0
    t, err = result.errors()          # the held estimate (the paper's): settling, as the metrics
    _, pose_err = result.pose_errors()  # the pose at every step (what a robot uses)
    for k in range(0, len(t), 150):   # every 5 s
        if not np.isnan(err[k]):
            print(f"  t {t[k]:5.1f} s  error {pose_err[k]:6.2f} m (held estimate {err[k]:6.2f} m)  "
                  f"particles {result.particles[k]:5d}")
    settle = first_in_band(t, err)
    valid = np.mean(result.scan_valid)
    plot = os.path.join(out, "localization_error.png")
    _plot_error(t, pose_err, err, settle, plot)
    duration = t[-1]
    print(f"{duration:.0f} s of driving localized in {elapsed:.1f} s "
          f"({duration / elapsed:.0f}x real time); valid scans {valid:.0%}")
    if settle is None:
        print(f"did NOT converge (final error {pose_err[-1]:.2f} m) -> {plot}")
    else:
        after = t >= settle
        print(f"settling time {settle:.1f} s, mean error after settling {np.nanmean(pose_err[after]):.3f} m "
              f"(held estimate, as the paper: {np.nanmean(err[after]):.3f} m), final error {pose_err[-1]:.3f} m "
              f"-> {plot}")


def _plot_error(t, pose_err, held_err, settle, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 3.5), dpi=110)
    ax.plot(t, held_err, lw=0.8, color="0.6", label="held estimate (the paper's)")
    ax.plot(t, pose_err, lw=1.2, label="pose at every step")
    ax.axhline(1.0, color="grey", ls="--", lw=1, label="1 m band")
    if settle is not None:
        ax.axvline(settle, color="green", ls=":", lw=1, label=f"settling {settle:.1f} s")
    ax.set_yscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("error (m)")
    ax.set_title("canopy MCL on the synthetic orchard, global start")
    ax.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def live_experiment(orchard_dir, gt, out, repetitions=3, rate_factor=10):
    from canopy_mcl.experiments.metrics import format_table
    images = [os.path.join(orchard_dir, s["image"]) for s in gt["snapshots"][:2]]
    results = os.path.join(out, "experiment_live")
    log_path = os.path.join(out, "experiment_live.log")
    with socket.socket() as sock:
        sock.bind(("localhost", 0))
        port = sock.getsockname()[1]
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{port}")
    cmd = ["roslaunch", "-p", str(port), "canopy_mcl", "experiment.launch", f"map_image:={images[0]}",
           f"tracking_image:={images[1]}", f"resolution:={gt['resolution']}", "trajectory:=wide_passage",
           f"repetitions:={repetitions}", f"rate_factor:={rate_factor}", f"out:={results}"]
    print("$ " + " ".join(cmd))
    t0 = time.perf_counter()
    with open(log_path, "w") as log:
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for line in proc.stdout:   # the player's progress on the console, everything in the log
            log.write(line)
            if "play_experiment:" in line:
                print("  " + line.split("play_experiment:", 1)[1].strip(), flush=True)
        proc.wait()
    metrics_path = os.path.join(results, "metrics.json")
    if not os.path.exists(metrics_path) or os.path.getmtime(metrics_path) < time.time() - (time.perf_counter() - t0):
        raise RuntimeError(f"the live experiment wrote no results (roslaunch exit {proc.returncode}); see {log_path}")
    with open(metrics_path) as f:
        m = json.load(f)
    print(format_table({ns: SimpleNamespace(**v) for ns, v in m.items()}))
    print(f"live ROS path, {time.perf_counter() - t0:.0f} s: results in {results} "
          f"(pictures {os.path.join(results, 'error.png')}, {os.path.join(results, 'trajectory.png')}); "
          f"roslaunch log {log_path}")


def package_file(*parts):
    try:
        import rospkg
        root = rospkg.RosPack().get_path("canopy_mcl")
    except Exception:   # not on a ROS package path: the source tree
        root = os.path.join(os.path.dirname(__file__), "..", "..", "..")
    return os.path.join(root, *parts)


def small_campaign(out):
    from canopy_mcl.campaigns import runner as campaign
    from canopy_mcl.campaigns.config import load
    from canopy_mcl.campaigns.report import write_report
    config = package_file("config", "campaign_demo.yaml")
    folder = os.path.join(out, "campaign")
    print(f"$ rosrun canopy_mcl run_campaign {config} --out {folder}")
    c = load(config)
    claim = campaign.claim_folder(folder, config)  # noqa: F841 (held until the campaign ends)
    with campaign.local_client() as client:
        report = campaign.run_campaign(c, folder, client)
    print(f"{report.done} runs done, {len(report.failed)} failed, {report.skipped} done before, of "
          f"{report.total}; {report.seconds:.0f} s")
    for run_id, message in report.failed:
        print(f"  failed: {run_id}: {message}")
    print(f"$ rosrun canopy_mcl report {folder}")
    text, _ = write_report(c, folder)
    print(text)
    print(f"tables: {os.path.join(folder, 'report', 'tables.md')}, {os.path.join(folder, 'report', 'experiments.csv')}; "
          f"figures (as paper Figure 5): {os.path.join(folder, 'report', 'figures')}")


def main(argv=None):
    p = tool_parser("run_demo", __doc__)
    p.add_argument("--out", default="output/demo", help="output folder")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    out = os.path.abspath(args.out)

    print("== 1/6 synthetic orchard ==")
    orchard_dir = os.path.join(out, "orchard")
    t0 = time.perf_counter()
    gt = write_dataset(DatasetRequest(out_dir=orchard_dir, seed=args.seed, snapshots=4))
    res = gt["resolution"]
    print(f"written to {orchard_dir} in {time.perf_counter() - t0:.1f} s "
          f"({len(gt['snapshots'])} snapshots, {gt['orchard']['trees']} trees, "
          f"ground_truth.yaml, overview.png)")

    print("== 2/6 canopy map of the map image (snapshot_00) ==")
    snap0 = gt["snapshots"][0]
    img0 = cv2.imread(os.path.join(orchard_dir, snap0["image"]))
    extraction = _core.extract_canopies(img0, res)
    truth = cv2.imread(os.path.join(orchard_dir, snap0["canopy_mask"]), cv2.IMREAD_GRAYSCALE) > 0
    iou = mask_iou(extraction.mask, truth)
    prefix = os.path.join(out, "map", "canopy_map")
    os.makedirs(os.path.dirname(prefix), exist_ok=True)
    built = _core.build_canopy_map(extraction.mask, res, prefix)
    print(f"{built['canopies']} canopies (IoU {iou:.3f} with the ground-truth mask) -> "
          f"{prefix}.yaml, {prefix}.pgm")

    print("== 3/6 one virtual canopy scan on the tracking image (snapshot_01) ==")
    snap1 = gt["snapshots"][1]
    img1 = cv2.imread(os.path.join(orchard_dir, snap1["image"]))
    mask1 = _core.extract_canopies(img1, res).mask
    # an aisle point: between the middle trees of the two middle rows
    rows, per_row = gt["orchard"]["rows"], gt["orchard"]["trees_per_row"]
    spots = []
    for t in gt["trees"]:
        if t["row"] == rows // 2 - 1 and not t["young"]:
            up = [u for u in gt["trees"] if u["row"] == t["row"] + 1 and u["index"] == t["index"]]
            if up:
                spots.append(((t["x"] + up[0]["x"]) / 2, (t["y"] + up[0]["y"]) / 2, abs(t["index"] - per_row // 2)))
    x, y, _ = min(spots, key=lambda s: s[2])
    a = np.array(snap1["world_to_pixel"])
    u, v = a[:, :2] @ [x, y] + a[:, 2] - 0.5  # pixel centres at integers for the scanner
    scan = _core.virtual_scan(mask1, float(u), float(v), res)
    picture = draw_scan(img1, scan, (u, v), res)
    half = int(scan["range_max"] / res) + 40
    crop = picture[max(0, int(v) - half):int(v) + half, max(0, int(u) - half):int(u) + half]
    scan_png = os.path.join(out, "virtual_scan.png")
    cv2.imwrite(scan_png, crop)
    finite = np.isfinite(scan["ranges"])
    print(f"scan at world ({x:.2f}, {y:.2f}) m: {scan['valid_beams']} of {len(scan['ranges'])} "
          f"beams hit a canopy, nearest {np.min(scan['ranges'][finite]):.2f} m -> {scan_png}")
    print("== 4/6 localization: map from snapshot_00, scans from snapshot_01 (registered), global start ==")
    localization_demo(gt, orchard_dir, res, out)
    print("== 5/6 one experiment through the live ROS path: both instances, wide passage, "
          "3 repetitions at 10x real time ==")
    live_experiment(orchard_dir, gt, out)
    print("== 6/6 a small campaign (config/campaign_demo.yaml: both instances, 3 trajectories, "
          "2 repetitions) on a local Dask cluster, and its tables ==")
    small_campaign(out)
    print(f"\ndemo done: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
