"""Campaign configs are checked before anything runs: each mistake named by its key or file."""
import math
import os

import numpy as np
import pytest
import yaml

from canopy_mcl.campaigns.config import CampaignError, load, parse, runs

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config")


def minimal(**over):
    d = {"orchards": [{"name": "a", "snapshots": 3}],
         "pairs": [{"orchard": "a", "map": 0, "tracking": 1}],
         "trajectories": ["wide_passage"], "repetitions": 2}
    d.update(over)
    return d


def test_the_default_campaign_has_the_size_of_table_6():
    c = load(os.path.join(CONFIG, "campaign_table6.yaml"))
    assert len(c.pairs) * len(c.trajectories) == 40
    all_runs = runs(c)
    assert len(all_runs) == 800 and len({r.id for r in all_runs}) == 800
    assert {r.instance for r in all_runs} == {"canopies", "trunks"}
    assert sorted({r.seed for r in all_runs}) == list(range(1, 11))


def test_the_full_heading_campaign_is_the_default_one_with_an_unknown_heading():
    full, default = (load(os.path.join(CONFIG, n)) for n in ("campaign_full_heading.yaml", "campaign_table6.yaml"))
    assert full.heading == "full" and default.heading == "narrow"
    assert full.params == {"initial_heading_min": -math.pi, "initial_heading_max": math.pi}
    assert runs(full) == runs(default)
    for key in ("orchards", "pairs", "trajectories", "noise", "instances", "repetitions", "seed", "time_limit"):
        assert getattr(full, key) == getattr(default, key), key


def test_the_turning_campaign_is_the_default_one_with_diff_drive_robots_and_an_unknown_heading():
    turning, default = (load(os.path.join(CONFIG, n)) for n in ("campaign_turning.yaml", "campaign_table6.yaml"))
    assert turning.vehicle == "diff" and default.vehicle == "omni" and turning.heading == "full"
    assert turning.params == {"initial_heading_min": -math.pi, "initial_heading_max": math.pi,
                              "odom_model_type": "diff-corrected"}
    assert runs(turning) == runs(default)
    for key in ("orchards", "pairs", "trajectories", "noise", "instances", "repetitions", "seed", "time_limit"):
        assert getattr(turning, key) == getattr(default, key), key
    # an amcl YAML's own motion model is kept; an unknown vehicle is named
    assert parse(minimal(vehicle="diff", params={"odom_model_type": "diff"})).params["odom_model_type"] == "diff"
    with pytest.raises(CampaignError, match="vehicle: unknown vehicle 'tank'"):
        parse(minimal(vehicle="tank"))


def test_the_camera_campaign_is_the_turning_one_seen_by_the_default_flight_profile():
    from canopy_mcl.experiments.camera_flight import FlightProfile
    camera, turning = (load(os.path.join(CONFIG, n)) for n in ("campaign_camera.yaml", "campaign_turning.yaml"))
    assert camera.camera == "perspective" and turning.camera == "ortho" and turning.flight is None
    assert FlightProfile(**camera.flight) == FlightProfile.load(os.path.join(CONFIG, "flight_default.yaml"))
    assert camera.instances == ["canopies"] and len(camera.pairs) * len(camera.trajectories) == 40
    assert [r for r in runs(turning) if r.instance == "canopies"] == runs(camera)
    for key in ("orchards", "pairs", "trajectories", "noise", "repetitions", "seed", "time_limit", "params",
                "heading", "vehicle"):
        assert getattr(camera, key) == getattr(turning, key), key


def test_a_camera_is_checked_as_run_experiment_checks_it(tmp_path):
    c = parse(minimal(camera="perspective", instances=["canopies"], flight={"altitude_m": 30},
                      canopy_height=1.0, canopy_relief=0.5))
    assert c.flight["altitude_m"] == 30 and c.flight["width_px"] == 1920
    assert (c.canopy_height, c.canopy_relief) == (1.0, 0.5)
    (tmp_path / "f.yaml").write_text("tilt_max_deg: 2\n")
    assert parse(minimal(camera="perspective", instances=["canopies"], flight="f.yaml"),
                 str(tmp_path)).flight["tilt_max_deg"] == 2
    refused = [
        (dict(camera="fisheye"), "camera: unknown camera 'fisheye' (known: ortho, perspective)"),
        (dict(flight={"altitude_m": 30}), "flight: applies to camera: perspective"),
        (dict(camera="perspective"), "instances: camera: perspective scans the canopies"),
        (dict(camera="perspective", instances=["canopies"], flight="none.yaml"), "none.yaml: no such flight profile"),
        (dict(camera="perspective", instances=["canopies"], flight={"altitude": 30}),
         "flight: flight profile: unknown keys altitude"),
        (dict(camera="perspective", instances=["canopies"], flight={"frame_rate_hz": 0}),
         "flight: flight profile: frame_rate_hz must be > 0"),
        (dict(camera="perspective", instances=["canopies"], canopy_height=-1), "config.canopy_height: must be >= 0"),
    ]
    for change, message in refused:
        with pytest.raises(CampaignError) as e:
            parse(minimal(**change), str(tmp_path))
        assert message in str(e.value), (change, str(e.value))


def test_a_heading_and_parameters_that_disagree_are_refused():
    with pytest.raises(CampaignError, match="heading: heading full sets initial_heading_min"):
        parse(minimal(heading="full", params={"initial_heading_min": -0.5}))
    with pytest.raises(CampaignError, match="heading: unknown heading range 'wide'"):
        parse(minimal(heading="wide"))
    assert parse(minimal(heading="narrow")).params["initial_heading_max"] == pytest.approx(0.087)


@pytest.mark.parametrize("change, message", [
    (dict(trajectory=["wide_passage"]), "config: unknown key trajectory"),
    (dict(pairs=[{"orchard": "a", "map": 0, "trackng": 1}]), "pairs[0]: unknown key trackng"),
    (dict(pairs=[{"orchard": "b"}]), "pairs[0].orchard: no orchard named 'b'"),
    (dict(pairs=[{"orchard": "a", "tracking": 3}]), "pairs[0].tracking: snapshot 3, but orchard 'a' has 3"),
    (dict(pairs=[{"map_image": "missing.jpg", "tracking_image": "x.jpg", "resolution": 0.026}]),
     "pairs[0].map_image: "),
    (dict(orchards=[{"name": "a", "spec": {"rowz": 3}}]), "orchards[0].spec: unknown key rowz"),
    (dict(trajectories=["zigzag"]), "trajectories[0]: unknown trajectory 'zigzag'"),
    (dict(noise=[{"name": "n", "scan_sigma": -1}]), "noise[0]"),
    (dict(noise=[{"name": "n", "odom_sigma": 0.1}]), "noise[0]: unknown key odom_sigma"),
    (dict(instances=["lidar"]), "instances[0]: unknown instance 'lidar'"),
    (dict(repetitions=2.9), "config.repetitions: expected a whole number, got 2.9"),
    (dict(time_limit=float("nan")), "config.time_limit: must be finite, got nan"),
    (dict(repetitions=True), "config.repetitions: expected a number, got True"),
    (dict(repetitions=0), "config.repetitions: must be >= 1"),
    (dict(params={"max_partcles": 10}), "params.max_partcles: unknown localizer parameter"),
    (dict(params={"laser_z_hit": "high"}), "params.laser_z_hit: must be a number, got 'high'"),
    (dict(params={"max_particles": 2.9}), "params.max_particles: must be an integer, got 2.9"),
    (dict(params={"laser_model_type": "beam"}), "params.laser_model_type: must be one of likelihood_field, "),
    (dict(params={"threads": 2}), "params.threads: a campaign runs one filter thread per Dask worker, got 2"),
    # a list given twice would count its runs twice and keep one result
    (dict(trajectories=["wide_passage", "wide_passage"]), "trajectories: 'wide_passage' is given twice"),
    (dict(instances=["canopies", "canopies"]), "instances: 'canopies' is given twice"),
    (dict(trajectories=[["wide_passage"]]), "trajectories[0]: expected a name, got a list"),
    # budgets, checked before anything is built
    (dict(repetitions=1e9), "2000000000 runs (1 pairs x 1 trajectories x 1 noise x 2 instances x 1000000000 "),
    (dict(orchards=[{"name": "a", "spec": {"rows": 100000, "trees_per_row": 100000}}]),
     "rows x trees_per_row = 100000 x 100000 planting positions, over the limit of 100000"),
    (dict(seed=-5), "config.seed: must be >= 0, got -5"),
    (dict(name=[["a"] * 3] * 3), "config.name: expected a name, got a list"),
    (dict(heading=["full"]), "heading: expected a name, got a list"),
    (dict(noise=[{"name": {"a": 1}}]), "noise[0].name: expected a name, got a dict"),
    (dict(seed=2**64 + 4), "config.seed: must be <= "),
])
def test_mistakes_are_named(change, message):
    with pytest.raises(CampaignError) as e:
        parse(minimal(**change))
    assert message in str(e.value)


def test_a_missing_image_is_named_with_its_path(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(minimal(orchards=[], pairs=[
        {"map_image": "maps/a.jpg", "tracking_image": "maps/b.jpg", "resolution": 0.026}])))
    with pytest.raises(CampaignError) as e:
        load(str(path))
    assert str(tmp_path / "maps" / "a.jpg") in str(e.value) and "no such file" in str(e.value)
    with pytest.raises(CampaignError, match="no such campaign config"):
        load(str(tmp_path / "none.yaml"))
    (tmp_path / "bad.yaml").write_text("pairs: [\n")
    with pytest.raises(CampaignError, match="not valid YAML"):
        load(str(tmp_path / "bad.yaml"))


def test_a_geotiff_pair_takes_its_scale_from_the_file_and_a_plain_image_must_give_one(tmp_path, write_geotiff):
    # ETRS89 / UTM 30N (EPSG:25830), as Spain's PNOA orthophotos
    write_geotiff(tmp_path / "map.tif", np.zeros((3, 30, 40), np.uint8), 25830, (600000.0, 0.25, 0, 4500000.0, 0, -0.25))
    (tmp_path / "plain.jpg").write_bytes(b"")   # existence is all the config checks
    c = parse(minimal(orchards=[], pairs=[{"map_image": "map.tif", "tracking_image": "plain.jpg"}]),
              base_dir=str(tmp_path))
    assert c.pairs[0].resolution == pytest.approx(0.25)
    with pytest.raises(CampaignError, match=r"pairs\[0\]\.resolution: not given, and the map image gives none"):
        parse(minimal(orchards=[], pairs=[{"map_image": "plain.jpg", "tracking_image": "map.tif"}]),
              base_dir=str(tmp_path))


BOMB = """\
a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]
b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]
c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]
d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]
e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]
f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e, *e]
g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f, *f]
h: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g, *g]
"""


@pytest.mark.parametrize("line, message", [
    ("repetitions: *h", "more than 100000 values once its YAML aliases are expanded"),
    ("trajectories: *h", "more than 100000 values once its YAML aliases are expanded"),
])
def test_a_yaml_alias_nest_is_refused_before_it_is_expanded(tmp_path, line, message):
    path = tmp_path / "bomb.yaml"
    path.write_text(BOMB + line + "\n")
    with pytest.raises(CampaignError) as e:
        load(str(path))
    assert message in str(e.value) and len(str(e.value)) < 300


@pytest.mark.parametrize("change, message", [
    (dict(repetitions=[[1] * 100] * 100), "config.repetitions: expected a number, got a list"),
    (dict(seed={"a": [1] * 1000}), "config.seed: expected a number, got a dict"),
    (dict(orchards=[{"name": "a", "spec": {"rows": [8] * 1000}}]), "orchards[0].spec.rows: expected a number or a name, got a list"),
])
def test_a_list_where_a_number_goes_is_named_in_one_short_line(change, message):
    with pytest.raises(CampaignError) as e:
        parse(minimal(**change))
    assert message in str(e.value) and len(str(e.value)) < 200, str(e.value)[:300]


@pytest.mark.parametrize("change, message", [
    (dict(trajectories=["wide_passage", "wide_passage"]), "'wide_passage' is given twice"),
    (dict(seed=-5), "config.seed: must be >= 0, got -5"),
    (dict(seed=2**64 + 4), "config.seed: must be <= "),
    (dict(repetitions=1e9), "2000000000 runs"),
], ids=["trajectory twice", "seed -5", "seed 2^64+4", "1e9 repetitions"])
def test_run_campaign_refuses_a_config_in_one_line_and_writes_nothing(tmp_path, change, message):
    import subprocess
    config = tmp_path / "c.yaml"
    config.write_text(yaml.safe_dump(minimal(**change)))
    out = tmp_path / "out"
    p = subprocess.run(["rosrun", "canopy_mcl", "run_campaign", str(config), "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in p.stderr, p.stderr
    assert not out.exists(), "nothing written for a config that is refused"


def test_a_pair_may_be_taken_as_aligned_and_its_tracking_image_under_other_light(tmp_path):
    (tmp_path / "a.tif").write_bytes(b"")
    pair = {"map_image": "a.tif", "tracking_image": "a.tif", "resolution": 0.2, "name": "a_other",
            "registration": "none", "tracking_light": "other"}
    c = parse(minimal(orchards=[], pairs=[pair]), str(tmp_path))
    assert (c.pairs[0].registration, c.pairs[0].tracking_light) == ("none", "other")
    assert (parse(minimal()).pairs[0].registration, parse(minimal()).pairs[0].tracking_light) == ("auto", "same")
    for key, value, message in [("registration", "sift", "pairs[0].registration: must be one of auto, none, got 'sift'"),
                                ("tracking_light", "dusk", "pairs[0].tracking_light: must be one of same, other")]:
        with pytest.raises(CampaignError) as e:
            parse(minimal(orchards=[], pairs=[{**pair, key: value}]), str(tmp_path))
        assert message in str(e.value)


def test_the_real_image_campaign_tracks_each_shared_image_in_both_lights():
    from conftest import REAL_DATA
    if not os.path.isdir(REAL_DATA):
        pytest.skip("no ../shared/data/real beside the repository")
    c = load(os.path.join(CONFIG, "campaign_real.yaml"))
    assert len(c.pairs) == 16 and {p.tracking_light for p in c.pairs} == {"same", "other"}
    assert all(p.registration == "none" and p.map_image == p.tracking_image for p in c.pairs)
    assert len(runs(c)) == 16 * 6 * 10 and c.instances == ["canopies"]
