#!/usr/bin/env python3
"""The registration baseline beside the filter, on the same camera flights.

For each experiment of a camera campaign (run_campaign CONFIG --out DIR, camera: perspective),
the same flight's frames, one every --every seconds, are registered to the map image on their
own (perception.frame_registration: SIFT, a homography, the vehicle's pixel through it) and the
vehicle's place compared with the truth. Beside them, the filter's figures of the same
experiments from DIR's finished runs. A fix more than the paper's band (1 m) off, or none, is a
failure.

    python3 bench/accuracy/camera_registration.py CONFIG DIR [--every 5] [--pairs plot_a_0-1,...] [--out FOLDER]

Prints Markdown tables per trajectory and per tracking flight (the light and season the map did
not see), and writes them with camera_registration.png (each fix's error against the filter's
error after settling, per experiment) under --out (default DIR/report).
"""
import argparse
import json
import os
import sys
import time
from collections import defaultdict

import numpy as np


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("config")
    p.add_argument("dir")
    p.add_argument("--every", type=float, default=5.0, help="s between the frames registered")
    p.add_argument("--pairs", help="comma-separated pair names (default: every pair of the config)")
    p.add_argument("--out")
    return p.parse_args(argv)


def filter_figures(c, out_dir, pair, trajectory):
    """Mean in-band rate, error after settling and convergence of the experiment's finished runs."""
    from canopy_mcl.campaigns.runner import run_path
    from canopy_mcl.campaigns.config import runs
    rows = []
    for r in runs(c):
        if r.pair == pair and r.trajectory == trajectory and os.path.exists(run_path(out_dir, r, "json")):
            with open(run_path(out_dir, r, "json")) as f:
                rows.append(json.load(f)["metrics"])
    if not rows:
        return None
    errors = [m["error_after_settling"] for m in rows if m["error_after_settling"] is not None]
    return {"runs": len(rows), "in_band": float(np.mean([m["in_band_rate"] for m in rows])),
            "converged": float(np.mean([m["convergence_rate"] for m in rows])),
            "error": float(np.mean(errors)) if errors else float("nan")}


def registration_errors(c, ctx, scene, trajectory, every_s, band):
    """Per registered frame: the fix's error (m), or None when the frame did not register."""
    from canopy_mcl import _core
    from canopy_mcl.experiments import camera_flight as cf
    from canopy_mcl.perception.frame_registration import FrameRegistrar
    from canopy_mcl.perception.registration import RegistrationError
    profile = cf.FlightProfile(**c.flight)
    camera = profile.camera()
    world = cf.top_view_world(scene.tracking_aligned, scene.scan_masks["canopies"], scene.resolution, profile)
    renderer = _core.ViewRenderer(camera)
    registrar = FrameRegistrar(scene.map_bgr, scene.resolution)
    frames = cf.flight_frames(trajectory.poses, trajectory.rate, profile)
    errors, last = [], -np.inf
    for f in frames:
        t = f.step / trajectory.rate
        if t - last < every_s:
            continue
        last = t
        image = cf.render_frame(renderer, world, f)
        try:
            fix = registrar.locate(image, camera.K, camera.D, f.pose.position[2], f.vehicle_px)
            errors.append(float(np.hypot(fix.x - trajectory.poses[f.step, 0], fix.y - trajectory.poses[f.step, 1])))
        except RegistrationError:
            errors.append(None)
    return errors


def summary(errors, band):
    fixes = [e for e in errors if e is not None]
    good = [e for e in fixes if e <= band]
    return {"frames": len(errors), "no_fix": len(errors) - len(fixes), "off": len(fixes) - len(good),
            "failure": 1 - len(good) / max(1, len(errors)),
            "median": float(np.median(good)) if good else float("nan"),
            "p90": float(np.percentile(good, 90)) if good else float("nan")}


def table(title, groups, band):
    lines = [f"{title}", "", "| | frames | no fix | fix > 1 m off | failure rate | error of the good fixes: median / p90 (m) "
             "| filter: runs | filter: in-band | filter: error after settling (m) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name, (errors, filt) in groups.items():
        s = summary(errors, band)
        f = filt or {"runs": 0, "in_band": float("nan"), "error": float("nan")}
        lines.append(f"| {name} | {s['frames']} | {s['no_fix']} | {s['off']} | {s['failure']:.2f} | "
                     f"{s['median']:.3f} / {s['p90']:.3f} | {f['runs']} | {f['in_band']:.3f} | {f['error']:.3f} |")
    return "\n".join(lines)


def main(argv=None):
    args = parse_args(argv)
    from canopy_mcl.campaigns.config import load
    from canopy_mcl.campaigns.runner import contexts, planned_trajectories, prepare_orchards
    from canopy_mcl.experiments import metrics
    from canopy_mcl.experiments.scene import prepare_scene
    from canopy_mcl.perception.imagery import read_top_view
    c = load(args.config)
    if c.camera != "perspective":
        print(f"{args.config}: not a camera campaign (camera: perspective)", file=sys.stderr)
        return 2
    out = args.out or os.path.join(args.dir, "report")
    os.makedirs(out, exist_ok=True)
    images = prepare_orchards(c, args.dir, progress=lambda s: None)
    ctxs = contexts(c, args.dir, images)
    band = metrics.BAND
    per_experiment, pairs = {}, {}
    t0 = time.perf_counter()
    chosen = set(args.pairs.split(",")) if args.pairs else None
    for p in c.pairs:
        if chosen is not None and p.name not in chosen:
            continue
        ctx = ctxs[(p.name, c.noise[0].name)]
        map_view, tracking_view = read_top_view(images[p.name][0]), read_top_view(images[p.name][1])
        scene = prepare_scene(map_view.bgr, tracking_view.bgr, images[p.name][2], seed=ctx.scene_seed,
                              map_valid=map_view.valid, tracking_valid=tracking_view.valid)
        scene.map_bgr = map_view.bgr
        trajectories = planned_trajectories(ctx, scene, list(c.trajectories))
        for name in c.trajectories:
            errors = registration_errors(c, ctx, scene, trajectories[name], args.every, band)
            filt = filter_figures(c, args.dir, p.name, name)
            per_experiment[(p.name, name)] = (errors, filt)
            pairs[p.name] = p
            s = summary(errors, band)
            print(f"  {p.name} / {name}: {s['frames']} frames, failure {s['failure']:.2f}, median "
                  f"{s['median']:.3f} m; filter {filt['error'] if filt else float('nan'):.3f} m "
                  f"({time.perf_counter() - t0:.0f} s)", flush=True)

    def grouped(key):
        groups = defaultdict(lambda: ([], []))
        for (pair, name), (errors, filt) in per_experiment.items():
            groups[key(pairs[pair], name)][0].extend(errors)
            if filt:
                groups[key(pairs[pair], name)][1].append(filt)
        return {k: (e, _mean_filter(f)) for k, (e, f) in groups.items()}

    text = "\n\n".join([
        table("Per trajectory:", grouped(lambda p, name: name), band),
        table("Per tracking flight (snapshot; the map is snapshot 0):",
              grouped(lambda p, name: f"snapshot {p.tracking}" if p.orchard else p.name), band),
        table("All:", grouped(lambda p, name: "all experiments"), band)])
    print(text)
    with open(os.path.join(out, "camera_registration.md"), "w") as f:
        f.write(text + "\n")
    plot(per_experiment, os.path.join(out, "camera_registration.png"))
    print(f"written: {os.path.join(out, 'camera_registration.md')}, {os.path.join(out, 'camera_registration.png')}")
    return 0


def _mean_filter(rows):
    if not rows:
        return None
    return {"runs": sum(r["runs"] for r in rows), "in_band": float(np.mean([r["in_band"] for r in rows])),
            "error": float(np.nanmean([r["error"] for r in rows]))}


def plot(per_experiment, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(10, 4.5))
    labels = []
    for i, ((pair, name), (errors, filt)) in enumerate(per_experiment.items()):
        fixes = [e for e in errors if e is not None]
        ax.scatter(np.full(len(fixes), i), np.minimum(fixes, 10), s=8, color="tab:orange", alpha=0.6,
                   label="registration: a frame's fix" if i == 0 else None)
        if filt:
            ax.scatter([i], [filt["error"]], marker="_", s=200, color="tab:blue",
                       label="filter: error after settling" if i == 0 else None)
        labels.append(f"{pair}/{name}")
    ax.set_yscale("log")
    ax.set_xticks(range(len(labels)), labels, rotation=90, fontsize=6)
    ax.axhline(1.0, color="grey", lw=0.5)
    ax.set_ylabel("error (m; fixes over 10 m drawn at 10)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    sys.exit(main())
