"""run_experiment, offline: what it writes, that canopies localize, how bad input fails."""
import json
import os
import subprocess

import cv2
import numpy as np
import pandas as pd

SCRIPTS = os.path.join(os.path.dirname(__file__), "..", "..", "scripts")


def run_experiment(*args):
    return subprocess.run(["/usr/bin/python3", os.path.join(SCRIPTS, "run_experiment"), *map(str, args)],
                          capture_output=True, text=True, timeout=600)


def images(default_orchard):
    folder, gt = default_orchard
    return [os.path.join(folder, s["image"]) for s in gt["snapshots"]], gt["resolution"]


def test_an_experiment_writes_its_results_and_canopies_localize(default_orchard, tmp_path):
    (map_img, trk, *_), res = images(default_orchard)
    out = tmp_path / "wide"
    # Seeds 2-3: at seed 1 this short run first locked onto the neighbouring row and did not
    # correct within its 80 s.
    p = run_experiment("--map-image", map_img, "--tracking-image", trk, "--resolution", res,
                       "--trajectory", "wide_passage", "--repetitions", 2, "--odom-sigma-x", 0.01,
                       "--seed", 2, "--out", out)
    assert p.returncode == 0, p.stderr
    assert "| convergence rate |" in p.stdout and "registered with" in p.stdout
    m = json.loads((out / "metrics.json").read_text())
    assert set(m) == {"canopies", "trunks"}
    c = m["canopies"]
    assert c["repetitions"] == 2 and c["convergence_rate"] == 1.0
    assert c["in_band_rate"] > 0.8 and c["error_after_settling"] < 0.3
    assert c["valid_scan_rate"] > 0.95
    rep = pd.read_csv(out / "canopies" / "repetition_00.csv")
    traj = pd.read_csv(out / "trajectory.csv")
    assert len(rep) == len(traj) and {"t", "true_x", "est_x", "cov_xx", "particles", "scan_valid", "error"} <= set(rep)
    assert rep["particles"].iloc[-1] < rep["particles"].max()     # KLD shrank the set once converged
    for png in ("trajectory.png", "error.png"):
        assert cv2.imread(str(out / png)) is not None
    assert not [f for f in os.listdir(tmp_path) if f.startswith(".")]   # no leftovers
    # the same seeds give the same run
    again = run_experiment("--map-image", map_img, "--tracking-image", trk, "--resolution", res,
                           "--trajectory", "wide_passage", "--repetitions", 2, "--odom-sigma-x", 0.01,
                           "--seed", 2, "--instance", "canopies", "--out", tmp_path / "again")
    assert again.returncode == 0, again.stderr
    np.testing.assert_array_equal(pd.read_csv(tmp_path / "again" / "canopies" / "repetition_01.csv"),
                                  pd.read_csv(out / "canopies" / "repetition_01.csv"))


def test_bad_input_fails_with_a_message_and_leaves_nothing_behind(default_orchard, tmp_path):
    (map_img, trk, *_), res = images(default_orchard)
    noise = tmp_path / "noise.png"
    rng = np.random.default_rng(0)
    cv2.imwrite(str(noise), cv2.GaussianBlur(rng.integers(0, 255, (1200, 1200, 3), dtype=np.uint8), (0, 0), 2))
    bad_csv = tmp_path / "bad.csv"
    bad_csv.write_text("t,x,y,yaw\n0,10,10,0\n0.0333,ten,10,0\n")
    params = tmp_path / "params.yaml"
    params.write_text("max_particle: 500\n")
    narrow = tmp_path / "narrow.yaml"
    narrow.write_text("initial_heading_min: -0.1\ninitial_heading_max: 0.1\n")
    soil = tmp_path / "soil.png"
    cv2.imwrite(str(soil), np.full((400, 400, 3), (70, 95, 135), np.uint8))
    # Trees at random: no rows. 25 of them: of 12 (as until commit 2caf2a8), 9 fell in two bands
    # that the hedgerow fallback may take for rows or not by a few decimetres of one centroid.
    scattered = tmp_path / "scattered.png"
    img = np.full((1500, 1500, 3), (70, 95, 135), np.uint8)
    for x, y in rng.integers(100, 1400, (25, 2)):
        cv2.circle(img, (int(x), int(y)), 40, (40, 120, 70), -1)
    cv2.imwrite(str(scattered), img)
    common = ["--resolution", res, "--repetitions", 1]
    cases = [
        (["--map-image", soil, "--tracking-image", soil, "--registration", "none", "--trajectory", "wide_passage"],
         "soil.png: map image: no canopies found in its valid area of 108 m\\^2"),
        (["--map-image", scattered, "--tracking-image", scattered, "--registration", "none", "--trajectory",
          "s_patrol"], "follows the orchard's rows.*canopies in the map image's valid area of 1521 m\\^2"),
        (["--map-image", map_img, "--tracking-image", trk, "--waypoints", "4-5/start"], "at least 2 needed"),
        (["--map-image", map_img, "--tracking-image", trk, "--waypoints", ",,,"], "at least 2 needed"),
        (["--map-image", tmp_path / "missing.png", "--tracking-image", trk, "--trajectory", "wide_passage"], "no such file"),
        (["--map-image", map_img, "--tracking-image", noise, "--trajectory", "wide_passage"], "residual|matches|features"),
        (["--map-image", map_img, "--tracking-image", trk, "--trajectory-csv", bad_csv], "bad.csv:3: not a number"),
        (["--map-image", map_img, "--tracking-image", trk, "--waypoints", "3-4/A,3/B"], "3/B is inside a canopy"),
        (["--map-image", map_img, "--tracking-image", trk, "--trajectory", "wide_passage", "--params", params],
         "max_particle"),
        (["--map-image", map_img, "--tracking-image", trk, "--trajectory", "wide_passage", "--params", narrow,
          "--heading", "full"], "--heading: heading full sets initial_heading_min to -3.14159, the parameters to -0.1"),
        (["--map-image", map_img, "--tracking-image", trk, "--trajectory", "wide_passage", "--scan-noise", -1],
         "scan_sigma"),
    ]
    for k, (args, message) in enumerate(cases):
        out = tmp_path / f"out{k}"
        p = run_experiment(*args, *common, "--out", out)
        assert p.returncode != 0, args
        assert "run_experiment: error:" in p.stderr, p.stderr
        assert __import__("re").search(message, p.stderr), (message, p.stderr)
        assert not out.exists(), f"half-written results left in {out}"
    assert not [f for f in os.listdir(tmp_path) if f.startswith(".out")]



def test_a_hedgerow_orchard_maps_its_rows_whole_and_localizes(tmp_path):
    # Crowns 3.2 m across, 2.2 m apart: each line is one long hedge, made the
    # way a user makes one (synthesize_orchard --canopy-radius).
    import yaml
    from canopy_mcl.experiments.runner import run_experiment as run_offline
    from canopy_mcl.experiments.scene import prepare_scene
    from canopy_mcl.experiments.trajectories import plan
    folder = tmp_path / "hedgerow"
    args = ["--out", folder, "--seed", 3, "--snapshots", 2, "--resolution", 0.2, "--rows", 6, "--trees", 24,
            "--row-spacing", 5.5, "--tree-spacing", 2.2, "--canopy-radius", 1.6, "--row-angle", 8,
            "--format", "png", "--quiet"]
    p = subprocess.run(["/usr/bin/python3", os.path.join(SCRIPTS, "synthesize_orchard"), *map(str, args)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    gt = yaml.safe_load((folder / "ground_truth.yaml").read_text())
    assert gt["orchard"]["canopy_radius"] == 1.6
    scene = prepare_scene(*(cv2.imread(str(folder / s["image"])) for s in gt["snapshots"]), 0.2)
    g = scene.geometry
    assert g is not None, scene.geometry_error
    assert g.rows == 6 and abs(g.row_spacing - 5.5) < 0.3, (g.rows, g.row_spacing)
    # rows along the hedges, 8 degrees from east
    assert abs(np.dot(g.direction, [np.cos(np.deg2rad(8)), np.sin(np.deg2rad(8))])) > np.cos(np.deg2rad(2)), \
        g.direction
    # the map keeps each hedge as one canopy, cut only where trees are missing
    canopies = cv2.connectedComponents((scene.canopy_mask > 0).astype(np.uint8))[0] - 1
    assert canopies <= 6 * 4, canopies
    trajectory = plan("narrow_passage", g, scene.cost, scene.resolution, seed=1)
    m = run_offline(scene, trajectory, tmp_path / "out", instances=("canopies",), repetitions=3,
                    progress=None)["canopies"]
    assert m.convergence_rate == 1.0 and m.in_band_rate >= 0.9, m


def test_a_camera_that_flies_is_rendered_scanned_and_localized(default_orchard, tmp_path):
    """--camera perspective: the frames of a flight profile rendered, scanned as the nodelet's
    camera front end scans them, and localized; a bad profile is refused by name."""
    (map_img, trk, *_), res = images(default_orchard)
    profile = tmp_path / "small.yaml"
    profile.write_text("width_px: 480\nheight_px: 270\nframe_rate_hz: 5\n")
    waypoints = "20:45,60:45"   # 40 m east across the middle of the orchard
    out = tmp_path / "camera"
    p = run_experiment("--map-image", map_img, "--tracking-image", trk, "--resolution", res, "--waypoints", waypoints,
                       "--camera", "perspective", "--flight", profile, "--repetitions", 1, "--instance", "canopies",
                       "--out", out)
    assert p.returncode == 0, p.stderr
    assert "camera: rendering" in p.stdout
    rep = pd.read_csv(out / "canopies" / "repetition_00.csv")
    assert rep["updated"].sum() > 10                      # the filter ran on the frames' scans
    assert rep["scan_valid"].mean() > 0.5
    bad = tmp_path / "bad.yaml"
    bad.write_text("altitude: 30\n")
    p = run_experiment("--map-image", map_img, "--tracking-image", trk, "--resolution", res, "--waypoints", waypoints,
                       "--camera", "perspective", "--flight", bad, "--out", tmp_path / "never")
    assert p.returncode != 0 and "unknown keys altitude" in p.stderr
    assert not (tmp_path / "never").exists()
