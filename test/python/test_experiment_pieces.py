"""The experiment's building blocks: orchard geometry, trajectories, trunks, noise, metrics."""
import os

import cv2
import numpy as np
import pytest

from canopy_mcl import _core

from canopy_mcl.experiments import metrics, noise as sensor_noise
from canopy_mcl.frames import pixel_to_world, world_to_pixel
from canopy_mcl.perception.geometry import GeometryError, find_rows
from canopy_mcl.experiments.trajectories import (TRAJECTORIES, TrajectoryError, load_trajectories, plan, read_csv,
                                                 save_trajectories)
from canopy_mcl.experiments.trunks import draw_trunks, trunk_masks


@pytest.fixture(scope="module")
def map_scene(default_orchard):
    folder, gt = default_orchard
    img = cv2.imread(os.path.join(folder, gt["snapshots"][0]["image"]))
    res = gt["resolution"]
    ex = _core.extract_canopies(img, res)
    centroids = pixel_to_world([c.centroid_px for c in ex.canopies], res, img.shape[0])
    return gt, ex, find_rows(centroids), _core.traversal_cost(ex.mask, res), res


def test_rows_and_tree_labels_are_found_from_the_canopies(map_scene):
    gt, _, g, _, _ = map_scene
    o = gt["orchard"]
    assert (g.rows, g.columns) == (o["rows"], o["trees_per_row"])
    assert abs(np.degrees(np.arctan2(g.direction[1], g.direction[0])) - o["row_angle_deg"]) < 0.5
    assert g.row_spacing == pytest.approx(o["row_spacing"], rel=0.03)
    assert g.tree_spacing == pytest.approx(o["tree_spacing"], rel=0.03)
    truth = {t["label"]: (t["x"], t["y"]) for t in gt["trees"]}
    near = [np.hypot(t["x"] - truth[t["label"]][0], t["y"] - truth[t["label"]][1]) < 1.0
            for t in g.trees if t["label"] in truth]
    # touching crowns merge into one canopy whose centroid lies between two trees: the rest match
    assert len(near) == len(g.trees) and np.mean(near) > 0.85
    assert g.label(3.5, 2) == "3-4/B" and g.label(3, 2.5) == "3/B-C"
    assert g.label(0, 0) == "0/start" and g.label(4.5, g.columns + 1) == "4-5/end"
    lower, upper = truth["3/B"], truth["4/B"]
    assert np.hypot(*(g.point(3.5, 2) - np.add(lower, upper) / 2)) < 0.5


def test_scattered_points_are_not_an_orchard():
    rng = np.random.default_rng(1)
    with pytest.raises(GeometryError, match="row"):
        find_rows(rng.uniform(0, 100, (40, 2)))
    with pytest.raises(GeometryError, match="too few"):
        find_rows([[0, 0], [1, 1]])


@pytest.mark.parametrize("name", TRAJECTORIES)
def test_each_trajectory_is_planned_at_the_speed_and_around_the_trunks(map_scene, name):
    gt, ex, g, cost, res = map_scene
    t = plan(name, g, cost, res, speed=1.0, rate=30.0)
    steps = np.hypot(*np.diff(t.poses[:, :2], axis=0).T)
    # one pose per frame at 1 m/s along the path (a chord across a corner of the 8-connected
    # path is a little shorter)
    assert steps.max() <= 1.0 / 30 + 1e-6 and np.mean(np.abs(steps - 1.0 / 30) < 0.002) > 0.95
    assert np.all(t.poses[:, 2] == 0)                           # the vehicle never turns
    px = np.round(world_to_pixel(t.poses[:, :2], res, cost.shape[0])).astype(int)
    assert np.all(np.isfinite(cost[px[:, 1], px[:, 0]]))        # never through a trunk
    under = np.mean(ex.mask[px[:, 1], px[:, 0]] > 0)
    assert under < (0.3 if name == "narrow_passage" else 0.05)
    if name != "coverage":
        assert t.waypoints[0][0].split("/")[0] in ("0", f"{g.rows // 2}-{g.rows // 2 + 1}", "3-4")


def test_coverage_sweeps_the_open_ground_of_any_map(map_scene):
    gt, ex, g, cost, res = map_scene
    for geometry in (g, None):   # along the rows, or without rows along the open ground's long axis
        t = plan("coverage", geometry, cost, res)
        # every open pixel (sampled) lies within a scan's reach (6.5 m) of the path
        from scipy.spatial import cKDTree
        ys, xs = np.nonzero(np.isfinite(cost[::50, ::50]) & (ex.mask[::50, ::50] == 0))
        open_xy = pixel_to_world(np.column_stack([xs * 50, ys * 50]), res, cost.shape[0])
        d, _ = cKDTree(t.poses[:, :2]).query(open_xy)
        assert np.mean(d < 6.5) > 0.9, np.mean(d < 6.5)
    with pytest.raises(TrajectoryError, match="follows the orchard's rows.*no planting lattice, so no rows"):
        plan("wide_passage", None, cost, res, no_rows_reason="no planting lattice, so no rows: only 12%")
    t = plan("waypoints", None, cost, res, waypoints=["5:5", "40:5"])
    assert np.hypot(*(t.poses[0, :2] - (5, 5))) < 1.0 and np.hypot(*(t.poses[-1, :2] - (40, 5))) < 1.0
    with pytest.raises(TrajectoryError, match="tree labels need the orchard's rows"):
        plan("waypoints", None, cost, res, waypoints=["5:5", "3-4/B"])
    with pytest.raises(TrajectoryError, match="at least 2"):
        plan("waypoints", g, cost, res, waypoints=["5:5"])


def test_the_wide_passage_keeps_to_the_middle_aisle(map_scene):
    gt, _, g, cost, res = map_scene
    t = plan("wide_passage", g, cost, res)
    across = t.poses[:, :2] @ g.normal
    middle = (g.row_offsets[g.rows // 2 - 1] + g.row_offsets[g.rows // 2]) / 2
    assert np.max(np.abs(across - middle)) < 1.0
    assert t.length > (g.columns + 1) * g.tree_spacing * 0.95


def test_waypoints_name_the_problem(map_scene):
    gt, _, g, cost, res = map_scene
    with pytest.raises(TrajectoryError, match="3/B is inside a canopy"):
        plan("custom", g, cost, res, waypoints=["3-4/A", "3/B"])
    with pytest.raises(TrajectoryError, match="outside the orchard"):
        plan("custom", g, cost, res, waypoints=["3-4/A", "30-31/B"])
    with pytest.raises(TrajectoryError, match="expected ROW"):
        plan("custom", g, cost, res, waypoints=["aisle three"])
    with pytest.raises(TrajectoryError, match="unknown trajectory"):
        plan("zigzag", g, cost, res)


def squared_distance_px(cost, res, x, y):
    """Each pixel's squared distance (px^2) to the map point (x, y) in metres."""
    h, w = cost.shape
    u, v = np.round(world_to_pixel(np.array([[x, y]]), res, h)[0]).astype(int)
    yy, xx = np.ogrid[:h, :w]
    return (xx - u) ** 2 + (yy - v) ** 2


def test_a_crown_leaning_into_the_aisle_does_not_drop_a_task(map_scene):
    # A crown over one of the series of tasks' aisle points (the ground around it impassable,
    # farther than the 1 m a user's waypoint may move, nearer than a quarter of the row spacing,
    # as a crown leaning into a real orchard's aisle): the task moves to the aisle's open ground
    # beside it instead of leaving the route; a waypoint the user names there is refused.
    gt, _, g, cost, res = map_scene
    before = plan("series_of_tasks", g, cost, res)
    label, x, y = before.waypoints[1]
    reach = (1.0 + g.row_spacing / 4) / 2
    assert reach > 1.2, g.row_spacing
    r = int(round(reach / res))
    leaning = cost.copy()
    leaning[squared_distance_px(cost, res, x, y) <= r * r] = np.inf
    after = plan("series_of_tasks", g, leaning, res)
    assert [p[0] for p in after.waypoints] == [p[0] for p in before.waypoints]
    moved = [p for p in after.waypoints if p[0] == label][0]
    assert reach - res < np.hypot(moved[1] - x, moved[2] - y) < g.row_spacing / 4 + res
    with pytest.raises(TrajectoryError, match=f"{label} is inside a canopy"):
        plan("custom", g, leaning, res, waypoints=[before.waypoints[0][0], label])


def test_an_unreachable_waypoint_is_named(map_scene):
    # a wall of impassable ground across the whole map: the far side cannot be reached
    gt, _, g, cost, res = map_scene
    h, w = cost.shape
    walled = cost.copy()
    walled[:, w // 2 - 2:w // 2 + 2] = np.inf
    a, b = (0.25 * w * res, 0.5 * h * res), (0.75 * w * res, 0.5 * h * res)
    with pytest.raises(TrajectoryError, match="no passable way"):
        plan("custom", g, walled, res, waypoints=[f"{a[0]:.2f}:{a[1]:.2f}", f"{b[0]:.2f}:{b[1]:.2f}"])


def test_a_named_trajectory_leaves_out_a_start_that_canopies_close_off(map_scene):
    # The narrow passage's first point in a pocket of open ground that canopies close off (as
    # at a coarse image's border behind merged crowns): the trajectory starts from the next
    # point instead of being refused; a user's waypoint there is refused, naming it.
    gt, _, g, cost, res = map_scene
    before = plan("narrow_passage", g, cost, res)
    label, x, y = before.waypoints[0]
    pocket = cost.copy()
    ring = squared_distance_px(cost, res, x, y)
    r = int(round(1.0 / res))
    pocket[(ring > r * r) & (ring <= (r + 3) ** 2)] = np.inf
    after = plan("narrow_passage", g, pocket, res)
    assert [p[0] for p in after.waypoints] == [p[0] for p in before.waypoints][1:]
    assert after.length > 0.8 * before.length
    with pytest.raises(TrajectoryError, match="no passable way"):
        plan("custom", g, pocket, res, waypoints=[label, before.waypoints[1][0]])


def test_trajectory_csv_round_trip_and_bad_rows(map_scene, tmp_path):
    gt, _, g, cost, res = map_scene
    t = plan("wide_passage", g, cost, res)
    path = tmp_path / "wide.csv"
    t.write_csv(path)
    back = read_csv(path)
    np.testing.assert_allclose(back.poses, t.poses, atol=1e-4)
    assert back.rate == pytest.approx(30.0)
    bad = {"t,x,y,yaw\n0,1,2,0\n0.0333,1,2,0\n0.0667,nan,2,0\n": ":4: expected 4 finite numbers",
           "t,x,y,yaw\n0,1,2,0\n0.0333,one,2,0\n": ":3: not a number",
           "t,x,y,yaw\n0,1,2,0\n0,1,2,0\n": "does not increase",
           "x,y\n1,2\n": "header",
           "t,x,y,yaw\n0,1,2,0\n0.1,1,2,0\n0.15,1,2,0\n": "time step varies"}
    for text, message in bad.items():
        path.write_text(text)
        with pytest.raises(TrajectoryError, match=message):
            read_csv(path)
    with pytest.raises(TrajectoryError, match="no such"):
        read_csv(tmp_path / "missing.csv")


def test_planned_trajectories_kept_as_arrays_read_back_the_same(map_scene, tmp_path):
    gt, _, g, cost, res = map_scene
    planned = {name: plan(name, g, cost, res) for name in ("wide_passage", "s_patrol")}
    path = tmp_path / "plans.npz"
    save_trajectories(path, planned)
    back = load_trajectories(path)
    assert list(back) == list(planned)
    for name, t in planned.items():
        assert np.array_equal(back[name].poses, t.poses) and back[name].rate == t.rate
        assert back[name].waypoints == t.waypoints and back[name].name == name
    np.savez(path, index=np.array("{}"), poses_0=np.zeros((3, 3)))
    with pytest.raises(TrajectoryError, match="names 0 trajectories, it holds 1"):
        load_trajectories(path)
    path.write_bytes(b"not an npz")
    with pytest.raises(TrajectoryError, match="plans.npz: not a trajectories file"):
        load_trajectories(path)


def test_trunks_share_their_draw_between_map_and_tracking():
    res = 0.026
    map_c = np.array([[100.0, 100.0], [300.0, 100.0], [500.0, 120.0]])
    trk_c = map_c[[2, 0]] + [[3.0, -2.0], [1.0, 1.0]]   # other order, a few px off, one tree missing
    m, t = trunk_masks(map_c, trk_c, (300, 700), res, (0.13, 0.02), seed=4)
    area = lambda mask, c: int(np.count_nonzero(mask[int(c[1]) - 15:int(c[1]) + 16, int(c[0]) - 15:int(c[0]) + 16]))
    assert area(m, map_c[2]) == area(t, trk_c[0]) and area(m, map_c[0]) == area(t, trk_c[1])
    assert area(t, map_c[1]) == 0
    r_px = 0.13 / res
    assert 0.5 * np.pi * r_px ** 2 < area(m, map_c[0]) < 2 * np.pi * r_px ** 2
    d = draw_trunks(500, res, (0.13, 0.02), seed=1)
    axes = np.array([a.axes_px for a in d])
    assert axes.min() >= 5 - 1 and axes.max() <= 5 + 1      # mean 5 px +- 2 std (1.5 px -> 1)
    assert len({a.angle_deg for a in d}) == 500


def test_odometry_noise_is_the_drift_plus_the_slippage_per_step():
    poses = np.column_stack([np.arange(3001) / 30.0, np.zeros(3001), np.zeros(3001)])
    noise = sensor_noise.NoiseModel(odom_sigma_x=0.01, odom_mu_x=0.002)
    odom = sensor_noise.odometry(poses, noise, np.random.default_rng(1))
    inc = np.diff(odom[:, 0]) - 1 / 30.0
    assert inc.mean() == pytest.approx(0.002, abs=0.0005) and inc.std() == pytest.approx(0.01, rel=0.05)
    assert np.all(np.diff(odom[:, 1]) == 0)
    clean = sensor_noise.odometry(poses, sensor_noise.NoiseModel(), np.random.default_rng(1))
    np.testing.assert_allclose(clean, poses - poses[0], atol=1e-9)
    # the paper's vehicle (heading 0): the robot's frame is the map's, and the odometry is, bit
    # for bit, the sum of the map-frame increments with the noise added there (its runs unchanged)
    wander = np.column_stack([np.cumsum(np.random.default_rng(2).random(500)),
                              np.cumsum(np.random.default_rng(3).random(500) - 0.5), np.zeros(500)])
    both = sensor_noise.NoiseModel(odom_sigma_x=0.02, odom_sigma_y=0.01, odom_mu_x=0.003, odom_mu_y=0.001)
    rng = np.random.default_rng(5)
    inc = np.diff(wander, axis=0)
    inc[:, 0] += both.odom_mu_x + both.odom_sigma_x * rng.standard_normal(len(inc))
    inc[:, 1] += both.odom_mu_y + both.odom_sigma_y * rng.standard_normal(len(inc))
    world_frame = np.vstack([np.zeros((1, 3)), np.cumsum(inc, axis=0)])
    assert np.array_equal(sensor_noise.odometry(wander, both, np.random.default_rng(5)), world_frame)
    with pytest.raises(ValueError, match="odom_sigma_x"):
        sensor_noise.NoiseModel(odom_sigma_x=-1)


def test_metrics_as_the_paper_computed_them():
    t = np.arange(6) / 1.0
    nan = np.nan
    cov = lambda v: np.array([np.full((2, 2), nan) if np.isnan(x) else np.diag([x, x]) for x in v])
    a = metrics.Repetition(t, np.array([nan, 5.0, 0.5, 2.0, 0.4, 0.3]), cov([nan, 2, 1, 1, 1, 1]),
                           np.array([1, 1, 0, 1, 1, 1], bool))
    b = metrics.Repetition(t, np.array([nan, nan, 4.0, 3.0, 2.0, 1.5]), cov([nan, nan, 3, 3, 3, 3]),
                           np.ones(6, bool))
    m = metrics.compute([a, b])
    assert m.convergence_rate == 0.5
    assert m.settling_time == 2.0                       # first entry, not "stays inside"
    assert m.in_band_rate == pytest.approx((3 / 6 + 0) / 2)
    assert m.uncertainty == pytest.approx((np.mean([2, 1, 1, 1, 1]) + 3) * np.sqrt(2) / 2)
    spread = [np.std([5.0]), np.std([0.5, 4.0]), np.std([2.0, 3.0]), np.std([0.4, 2.0]), np.std([0.3, 1.5])]
    assert m.variance == pytest.approx(np.mean(spread))
    assert m.valid_scan_rate == pytest.approx(11 / 12)
    assert m.final_error == pytest.approx((0.3 + 1.5) / 2)
    assert m.error_after_settling == pytest.approx(np.mean([0.5, 2.0, 0.4, 0.3]))
    assert m.error_at_updates is None                   # no update steps given
    a.updated = np.array([1, 0, 1, 0, 0, 1], bool)      # the held estimate between: not counted
    assert metrics.compute([a, b]).error_at_updates == pytest.approx(np.mean([0.5, 0.3]))
    # the pose at every step, where known, is the error after settling; the held one beside it
    a.pose_errors = np.array([nan, 4.0, 0.3, 0.6, 0.2, 0.1])
    m = metrics.compute([a, b])
    assert m.error_after_settling == pytest.approx(np.mean([0.3, 0.6, 0.2, 0.1]))
    assert m.held_error_after_settling == pytest.approx(np.mean([0.5, 2.0, 0.4, 0.3]))
    # the confidence flag: of the flagged steps, those in band; of the settled steps, the flagged
    a.converged = np.array([0, 1, 1, 1, 0, 1], bool)
    b.converged = np.zeros(6, bool)
    m = metrics.compute([a, b])
    assert m.trusted_in_band == pytest.approx(3 / 4)     # step 1 flagged at 4.0 m
    assert m.flagged_after_settling == pytest.approx(3 / 4)


def test_results_json_is_strict_json_with_null_for_missing_values(tmp_path):
    import json
    from canopy_mcl import atomic
    path = tmp_path / "metrics.json"
    atomic.write_json(path, {"final_error": float("nan"), "errors": [float("inf"), 1.5],
                             "settling": np.float64("nan"), "runs": np.int64(3), "ok": True})
    def refuse(name):
        raise ValueError(f"not JSON: {name}")
    data = json.loads(path.read_text(), parse_constant=refuse)
    assert data == {"final_error": None, "errors": [None, 1.5], "settling": None, "runs": 3, "ok": True}


def test_a_repetitions_csv_reads_back_as_it_was_recorded(tmp_path):
    # The report recomputes every metric from these CSVs: NaN (no estimate yet) must stay NaN,
    # flags and counts integers, coordinates exact to 9 significant digits.
    from canopy_mcl.experiments.runner import RepetitionResult, read_repetition_csv
    from canopy_mcl.localization.simulation import RunResult
    rng = np.random.default_rng(4)
    n = 50
    est = rng.uniform(-50, 150, (n, 3))
    est[:3] = np.nan
    cov = np.tile(np.diag([0.04, 0.05, 0.01]), (n, 1, 1))
    cov[:, 0, 1] = cov[:, 1, 0] = -1.25e-7
    cov[:3] = np.nan
    run = RunResult(times=np.arange(n) / 30.0, truth=np.column_stack([rng.uniform(0, 100, (n, 2)), np.zeros(n)]),
                    estimates=est, covariances=cov, particles=rng.integers(1000, 20001, n),
                    scan_valid=rng.random(n) < 0.9, updated=rng.random(n) < 0.3, poses=est + 0.01,
                    converged=rng.random(n) < 0.5, cluster_weight=rng.random(n))
    path = tmp_path / "repetition_00.csv"
    RepetitionResult("canopies", 0, 1, run, 0.0).write_csv(path)
    back = read_repetition_csv(path, "canopies", 0).run
    assert path.read_text().splitlines()[0].startswith("t,true_x,true_y,est_x,est_y,est_yaw,cov_xx")
    np.testing.assert_allclose(back.estimates, est, rtol=1e-8, equal_nan=True)
    np.testing.assert_allclose(back.poses, est + 0.01, rtol=1e-8, equal_nan=True)
    np.testing.assert_allclose(back.covariances[:, :2, :2], cov[:, :2, :2], rtol=1e-8, equal_nan=True)
    np.testing.assert_array_equal(back.particles, run.particles)
    assert back.particles.dtype.kind == "i"
    for name in ("scan_valid", "updated", "converged"):
        np.testing.assert_array_equal(getattr(back, name), getattr(run, name))
    np.testing.assert_allclose(back.cluster_weight, run.cluster_weight, rtol=1e-8)
    np.testing.assert_allclose(back.times, run.times, rtol=1e-8)
