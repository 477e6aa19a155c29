"""Bad input: each case is a command, its exit status, a part of the one-line message
and what must not have been written. The tools are run as a user runs them (scripts/)."""
import os
import subprocess

import cv2
import numpy as np
import pytest
import yaml

from canopy_mcl import _core
from canopy_mcl.campaigns import runner
from canopy_mcl.campaigns.config import CampaignError

SCRIPTS = os.path.join(os.path.dirname(__file__), "..", "..", "scripts")
NO_MASTER = {"ROS_MASTER_URI": "http://127.0.0.1:9"}   # nothing listens there


def tool(name, *args, env=None):
    return subprocess.run(["/usr/bin/python3", os.path.join(SCRIPTS, name), *map(str, args)],
                          capture_output=True, text=True, timeout=120, env={**os.environ, **(env or {})})


@pytest.fixture(scope="module")
def inputs(default_orchard, tmp_path_factory):
    folder, gt = default_orchard
    d = tmp_path_factory.mktemp("bad_input")
    jpg = os.path.join(folder, gt["snapshots"][0]["image"])
    with open(jpg, "rb") as f:
        data = f.read()
    (d / "truncated.jpg").write_bytes(data[: len(data) // 2])
    ok, png = cv2.imencode(".png", cv2.imread(jpg))
    (d / "truncated.png").write_bytes(png.tobytes()[: len(png) // 2])
    (d / "copy.jpg").write_bytes(data)
    campaign = {"name": "t", "orchards": [{"name": "o", "snapshots": 2, "spec": {"rows": 3, "trees_per_row": 4}}],
                "pairs": [{"orchard": "o", "map": 0, "tracking": 1}], "trajectories": ["wide_passage"],
                "instances": ["canopies"], "repetitions": 1}
    (d / "campaign.yaml").write_text(yaml.safe_dump(campaign))
    escaping = dict(campaign, pairs=[{"orchard": "o", "map": 0, "tracking": 1, "name": "../../escaped"}])
    (d / "escaping.yaml").write_text(yaml.safe_dump(escaping))
    (d / "lots.yaml").write_text('max_particles: "lots"\n')
    (d / "typo.yaml").write_text("max_particle: 5000\n")
    for key, value in (("fractional", {"repetitions": 2.9}), ("nan_limit", {"time_limit": float("nan")})):
        (d / f"{key}.yaml").write_text(yaml.safe_dump(dict(campaign, **value)))
    (d / "empty.jpg").write_bytes(b"")
    os.mkfifo(d / "fifo.png")
    (d / "folder.jpg").mkdir()
    (d / "loop.jpg").symlink_to(d / "loop.jpg")
    # small files that claim 100000 x 100000 px: a PNG header, and a sparse GeoTIFF
    import struct
    import zlib
    ok, png = cv2.imencode(".png", np.zeros((2, 2, 3), np.uint8))
    png = bytearray(png.tobytes())
    ihdr = struct.pack(">II", 100000, 100000) + bytes(png[24:29])
    png[16:29] = ihdr
    png[29:33] = struct.pack(">I", zlib.crc32(b"IHDR" + ihdr) & 0xFFFFFFFF)
    (d / "huge.png").write_bytes(bytes(png))
    from osgeo import gdal, osr
    gt = gdal.GetDriverByName("GTiff").Create(str(d / "huge.tif"), 100000, 100000, 3, gdal.GDT_Byte,
                                              options=["SPARSE_OK=TRUE", "TILED=YES"])
    srs = osr.SpatialReference()
    srs.ImportFromEPSG(32633)
    gt.SetProjection(srs.ExportToWkt())
    gt.SetGeoTransform((600000, 0.2, 0, 4500000, 0, -0.2))
    gt = None
    # GeoTIFFs whose georeference or bands are not what they claim
    for name, epsg, geotransform, interps in [
            ("utm_as_4326", 4326, (601594.8, 0.2, 0, 4568495.6, 0, -0.2), None),
            ("sheared", 32633, (601594.8, 0.2, 0.05, 4568495.6, 0, -0.2), None),
            ("grey", 32633, (601594.8, 0.2, 0, 4568495.6, 0, -0.2), [gdal.GCI_GrayIndex]),
            ("nir_first", 32633, (601594.8, 0.2, 0, 4568495.6, 0, -0.2), [gdal.GCI_Undefined] * 4)]:
        ds = gdal.GetDriverByName("GTiff").Create(str(d / f"{name}.tif"), 60, 40, len(interps or [0] * 3), gdal.GDT_Byte)
        ds.SetGeoTransform(geotransform)
        srs = osr.SpatialReference()
        srs.ImportFromEPSG(epsg)
        ds.SetProjection(srs.ExportToWkt())
        for i, interp in enumerate(interps or []):
            ds.GetRasterBand(i + 1).SetColorInterpretation(interp)
        ds = None
    (d / "text.jpg").write_text("not an image\n")
    cv2.imwrite(str(d / "one_pixel.png"), np.full((1, 1, 3), 90, np.uint8))
    cv2.imwrite(str(d / "bare_soil.png"), np.full((600, 800, 3), (60, 110, 150), np.uint8))
    header = "t,x,y,yaw\n"
    (d / "nan.csv").write_text(header + "0.0,10,10,0\n0.1,nan,10,0\n0.2,10.2,10,0\n")
    (d / "unsorted.csv").write_text(header + "0.0,10,10,0\n0.2,10.1,10,0\n0.1,10.2,10,0\n")
    (d / "columns.csv").write_text("t,x,y\n0.0,10,10\n0.1,10.1,10\n")
    thresholds = d / "thresholds.yaml"
    thresholds.write_text(f"image: {jpg}\nresolution: 0.026\norigin: [0, 0, 0]\nnegate: 0\n"
                          "occupied_thresh: 0.1\nfree_thresh: 0.9\n")
    (d / "nan_origin.yaml").write_text(f"image: {jpg}\nresolution: 0.026\norigin: [.nan, 0, 0]\nnegate: 0\n"
                                       "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    (d / "negate_yes.yaml").write_text(f"image: {jpg}\nresolution: 0.026\norigin: [0, 0, 0]\nnegate: yes\n"
                                       "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    import rosbag
    from std_msgs.msg import String
    with rosbag.Bag(str(d / "no_topics.bag"), "w") as bag:
        for k in range(10):
            bag.write("/chatter", String(data=f"{k}"), rospy_time(k + 1))
    with rosbag.Bag(str(d / "corrupt.bag"), "w", chunk_threshold=4096) as bag:
        for k in range(200):
            bag.write("/chatter", String(data="x" * 200), rospy_time(k + 1))
    raw = bytearray((d / "corrupt.bag").read_bytes())
    raw[len(raw) // 2: len(raw) // 2 + 64] = b"\xff" * 64
    (d / "corrupt.bag").write_bytes(bytes(raw))
    return d, jpg


def rospy_time(seconds):
    import rospy
    return rospy.Time.from_sec(seconds)


# (case, command: tool and arguments with {d} the inputs' folder and {jpg} a good snapshot,
#  exit status, part of the message, paths under {d} that must not exist afterwards)
CASES = [
    ("truncated JPEG", ["build_canopy_map", "{d}/truncated.jpg", "--resolution", "0.026", "--out", "{d}/m"],
     2, "truncated or corrupt", ["m.yaml", "m.pgm"]),
    ("truncated PNG", ["extract_canopies", "{d}/truncated.png", "--resolution", "0.026", "--out", "{d}/mask.png"],
     2, "truncated or corrupt", ["mask.png"]),
    ("output replaces the input", ["extract_canopies", "{d}/copy.jpg", "--resolution", "0.026", "--out", "{d}/copy.jpg"],
     2, "is the input image", []),
    ("unknown output extension", ["extract_canopies", "{jpg}", "--resolution", "0.026", "--out", "{d}/mask.xyz"],
     2, "unknown image extension", ["mask.xyz"]),
    ("synthetic snapshot too large", ["synthesize_orchard", "--out", "{d}/huge", "--resolution", "0.0005"],
     2, "Mpx limit", ["huge"]),
    ("negative worker count", ["run_campaign", "{d}/campaign.yaml", "--out", "{d}/c1", "--workers", "-1"],
     2, "must be 0 (one per core) or more", ["c1"]),
    ("pair name leaving --out", ["run_campaign", "{d}/escaping.yaml", "--out", "{d}/c2/a/b"],
     2, "is not a plain name", ["c2/a/b/scenes", "escaped", "c2/escaped"]),
    ("parameter of the wrong kind", ["run_experiment", "--map-image", "{jpg}", "--tracking-image", "{jpg}",
                                     "--resolution", "0.026", "--trajectory", "wide_passage", "--params",
                                     "{d}/lots.yaml", "--out", "{d}/e"],
     2, "max_particles: must be a number, got 'lots'", ["e"]),
    ("a ROS node without a master", ["play_experiment"], 2, "no ROS master at http://127.0.0.1:9", []),
    ("image without canopies", ["extract_canopies", "{d}/bare_soil.png", "--resolution", "0.026", "--out",
                                "{d}/soil_mask.png"], 2, "no canopies", ["soil_mask.png"]),
    ("one waypoint", ["run_experiment", "--map-image", "{jpg}", "--tracking-image", "{jpg}", "--resolution", "0.026",
                      "--waypoints", "4-5/A", "--out", "{d}/w1"], 2, "1 waypoint(s), at least 2 needed", ["w1"]),
    ("empty waypoints", ["run_experiment", "--map-image", "{jpg}", "--tracking-image", "{jpg}", "--resolution",
                         "0.026", "--waypoints", ",,,", "--out", "{d}/w0"], 2, "0 waypoint(s), at least 2", ["w0"]),
    ("negative camera relief", ["run_experiment", "--map-image", "{jpg}", "--tracking-image", "{jpg}",
                                        "--resolution", "0.026", "--trajectory", "wide_passage", "--camera",
                                        "perspective", "--canopy-relief", "-1", "--out", "{d}/cp"],
     2, "--canopy-relief: metres >= 0, with --camera perspective", ["cp"]),
    ("fractional repetitions", ["run_campaign", "{d}/fractional.yaml", "--out", "{d}/c3"],
     2, "repetitions", ["c3"]),
    ("NaN time limit", ["run_campaign", "{d}/nan_limit.yaml", "--out", "{d}/c4"], 2, "time_limit", ["c4"]),
    ("resolution too fine", ["extract_canopies", "{jpg}", "--resolution", "1e-9", "--out", "{d}/fine.png"],
     2, "at 1e-09 m/px (is it a top view of an orchard, at this scale?)", ["fine.png"]),
    ("bag with a corrupted chunk", ["bag_metrics", "{d}/corrupt.bag", "--out", "{d}/m1"], 2, "corrupt.bag", ["m1"]),
    ("bag without the topics", ["bag_metrics", "{d}/no_topics.bag", "--out", "{d}/m2"],
     2, "no messages on /amcl_pose", ["m2"]),
    ("PNG claiming 100000 x 100000 px", ["extract_canopies", "{d}/huge.png", "--resolution", "0.026", "--out",
                                         "{d}/h1.png"], 2, "100000 x 100000 px (10000 Mpx) is over the 400 Mpx limit",
     ["h1.png"]),
    ("sparse GeoTIFF claiming 100000 x 100000 px", ["build_canopy_map", "{d}/huge.tif", "--out", "{d}/h2"], 2,
     "(set CANOPY_MCL_MAX_PIXELS to read larger images)", ["h2.yaml", "h2.pgm"]),
    ("GeoTIFF in EPSG:4326 carrying UTM numbers", ["build_canopy_map", "{d}/utm_as_4326.tif", "--out", "{d}/g1"], 2,
     "is geographic, but its pixels would be 0.2 degrees wide", ["g1.yaml", "g1.pgm"]),
    ("sheared geotransform", ["build_canopy_map", "{d}/sheared.tif", "--out", "{d}/g2"], 2,
     "the geotransform is sheared", ["g2.yaml", "g2.pgm"]),
    ("GeoTIFF of one grey band", ["extract_canopies", "{d}/grey.tif", "--out", "{d}/g3.png"], 2,
     "1 band(s) (gray) without red, green and blue among them", ["g3.png"]),
    ("GeoTIFF of four untagged bands (near-infrared first)", ["build_canopy_map", "{d}/nir_first.tif", "--out",
                                                              "{d}/g4"], 2,
     "4 band(s) (gray, undefined, undefined, undefined) without red, green and blue", ["g4.yaml", "g4.pgm"]),
    ("FIFO as the output", ["extract_canopies", "{jpg}", "--resolution", "0.026", "--out", "{d}/fifo.png"], 2,
     "fifo.png: exists and is not a regular file", []),
    ("FIFO as the input", ["extract_canopies", "{d}/fifo.png", "--resolution", "0.026", "--out", "{d}/f1.png"], 2,
     "fifo.png: is not a regular file (a FIFO, socket or device)", ["f1.png"]),
    ("folder as the input", ["build_canopy_map", "{d}/folder.jpg", "--resolution", "0.026", "--out", "{d}/f2"], 2,
     "folder.jpg: is a folder, not an image file", ["f2.yaml"]),
    ("symlink loop as the input", ["extract_canopies", "{d}/loop.jpg", "--resolution", "0.026", "--out",
                                   "{d}/f3.png"], 2, "loop.jpg: a symlink that leads nowhere", ["f3.png"]),
    # the cases that already worked, kept so
    ("missing image", ["extract_canopies", "{d}/missing.jpg", "--resolution", "0.026", "--out", "{d}/o1.png"],
     2, "missing.jpg: no such file", ["o1.png"]),
    ("empty image file", ["extract_canopies", "{d}/empty.jpg", "--resolution", "0.026", "--out", "{d}/o2.png"],
     2, "empty.jpg", ["o2.png"]),
    ("text as an image", ["build_canopy_map", "{d}/text.jpg", "--resolution", "0.026", "--out", "{d}/o3"],
     2, "text.jpg", ["o3.yaml", "o3.pgm"]),
    ("1 x 1 image", ["extract_canopies", "{d}/one_pixel.png", "--resolution", "0.026", "--out", "{d}/o4.png"],
     2, "one_pixel.png", ["o4.png"]),
    ("resolution 0", ["extract_canopies", "{jpg}", "--resolution", "0", "--out", "{d}/o5.png"],
     2, "--resolution", ["o5.png"]),
    ("negative resolution", ["build_canopy_map", "{jpg}", "--resolution", "-0.026", "--out", "{d}/o6"],
     2, "--resolution", ["o6.yaml", "o6.pgm"]),
    ("NaN resolution", ["extract_canopies", "{jpg}", "--resolution", "nan", "--out", "{d}/o7.png"],
     2, "--resolution", ["o7.png"]),
    ("resolution not a number", ["extract_canopies", "{jpg}", "--resolution", "abc", "--out", "{d}/o8.png"],
     2, "--resolution", ["o8.png"]),
    ("output in a read-only folder", ["extract_canopies", "{jpg}", "--resolution", "0.026", "--out",
                                      "/proc/canopy_mask.png"], 2, "/proc/canopy_mask.png", []),
    ("output folder that cannot be made", ["build_canopy_map", "{jpg}", "--resolution", "0.026", "--out",
                                           "/proc/no_such_folder/map"], 2, "/proc/no_such_folder", []),
    ("trajectory CSV with NaN", ["run_experiment", "--map-image", "{jpg}", "--tracking-image", "{jpg}",
                                 "--resolution", "0.026", "--trajectory-csv", "{d}/nan.csv", "--out", "{d}/t1"],
     2, "nan.csv:3: expected 4 finite numbers", ["t1"]),
    ("unsorted trajectory CSV", ["run_experiment", "--map-image", "{jpg}", "--tracking-image", "{jpg}",
                                 "--resolution", "0.026", "--trajectory-csv", "{d}/unsorted.csv", "--out", "{d}/t2"],
     2, "does not increase", ["t2"]),
    ("trajectory CSV missing a column", ["run_experiment", "--map-image", "{jpg}", "--tracking-image", "{jpg}",
                                         "--resolution", "0.026", "--trajectory-csv", "{d}/columns.csv",
                                         "--out", "{d}/t3"], 2, "expected the header 't,x,y,yaw'", ["t3"]),
    ("parameter name with a typo", ["run_experiment", "--map-image", "{jpg}", "--tracking-image", "{jpg}",
                                    "--resolution", "0.026", "--trajectory", "wide_passage", "--params",
                                    "{d}/typo.yaml", "--out", "{d}/e2"], 2, "max_particle", ["e2"]),
]


@pytest.mark.parametrize("case, command, status, message, absent", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_refused_in_one_line(inputs, case, command, status, message, absent):
    d, jpg = inputs
    p = tool(*[a.format(d=d, jpg=jpg) for a in command], env=NO_MASTER)
    assert p.returncode == status, (case, p.returncode, p.stderr[-500:])
    assert message in p.stderr, (case, p.stderr[-500:])
    assert "Traceback" not in p.stderr, case
    if status == 2:   # one line naming the problem (after argparse's usage, for a bad option)
        said = [line for line in p.stderr.splitlines() if line.strip() and not line.startswith(("usage:", " "))]
        assert len(said) == 1, (case, p.stderr[-1000:])
    for a in absent:
        assert not os.path.exists(os.path.join(d, a)), (case, a)


def test_a_resolution_far_too_coarse_does_not_ask_for_gigabytes(inputs):
    # 3 m/px on a 0.026 m/px snapshot: the auto mode brings coarse images up towards 0.13 m/px,
    # at most 2.5 times; 23 times would want about 2 GB for this 400 x 400 crop. Under a 1.2 GB
    # address-space limit the tool must still end as it does on any image without canopies.
    import resource
    d, jpg = inputs
    crop = os.path.join(d, "crop_400.png")
    cv2.imwrite(crop, cv2.imread(jpg)[:400, :400])

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (1200 * 2 ** 20, 1200 * 2 ** 20))
    p = subprocess.run(["/usr/bin/python3", os.path.join(SCRIPTS, "extract_canopies"), crop, "--resolution", "3",
                        "--out", os.path.join(d, "crop_mask.png")], capture_output=True, text=True, timeout=120,
                       preexec_fn=limit)
    assert p.returncode == 2 and "no canopies found" in p.stderr, p.stderr[-500:]


def test_a_node_prints_its_help_without_a_master():
    p = tool("play_experiment", "--help", env=NO_MASTER)
    assert p.returncode == 0 and "usage: play_experiment" in p.stdout, p.stderr[-500:]


def test_ctrl_c_ends_a_tool_in_one_line_and_leaves_no_partial_output(inputs, tmp_path):
    import signal
    import time
    d, jpg = inputs
    out = tmp_path / "e"
    proc = subprocess.Popen(["/usr/bin/python3", os.path.join(SCRIPTS, "run_experiment"), "--map-image", jpg,
                             "--tracking-image", jpg, "--resolution", "0.026", "--trajectory", "wide_passage",
                             "--out", out], stderr=subprocess.PIPE, text=True, env={**os.environ, **NO_MASTER},
                            # as from a terminal: a harness started in the background ignores SIGINT
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(8)   # into the experiment's work
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "run_experiment: interrupted" in err and "Traceback" not in err, err[-500:]
    assert not out.exists()


def test_a_campaign_folder_is_claimed_once_and_resumes_by_the_parsed_config(tmp_path):
    config = tmp_path / "campaign.yaml"
    config.write_text("name: t\npairs: [{orchard: o}]\norchards: [{name: o}]\ntrajectories: [wide_passage]\n")
    out = str(tmp_path / "out")
    claim = runner.claim_folder(out, str(config))
    with pytest.raises(CampaignError, match="another run_campaign is running on it"):
        runner.claim_folder(out, str(config))
    claim.close()
    commented = tmp_path / "commented.yaml"
    commented.write_text("# the same campaign, with a comment\n" + config.read_text().replace("[wide_passage]",
                                                                                                "[ wide_passage ]"))
    runner.claim_folder(out, str(commented)).close()   # same campaign: resumes
    other = tmp_path / "other.yaml"
    other.write_text(config.read_text().replace("wide_passage", "narrow_passage"))
    with pytest.raises(CampaignError, match="holds a campaign of another config"):
        runner.claim_folder(out, str(other))


def test_no_tool_deletes_or_writes_through_what_it_did_not_write(inputs, tmp_path):
    d, jpg = inputs
    user = tmp_path / "U"   # a user's folder, with a file where the campaign would put an orchard
    (user / "orchards" / "o").mkdir(parents=True)
    (user / "orchards" / "o" / "photo.jpg").write_text("x")
    p = tool("run_campaign", d / "campaign.yaml", "--out", user, env=NO_MASTER)
    assert p.returncode == 2 and "is not empty and holds no campaign (no campaign.yaml)" in p.stderr, p.stderr
    assert (user / "orchards" / "o" / "photo.jpg").read_text() == "x" and not (user / ".lock").exists()
    (tmp_path / "root").symlink_to("/")
    p = tool("run_campaign", d / "campaign.yaml", "--out", tmp_path / "root", env=NO_MASTER)
    assert p.returncode == 2 and "holds no campaign" in p.stderr, p.stderr
    results = tmp_path / "results"   # a folder of the user's, given to run_experiment with --overwrite
    results.mkdir()
    (results / "notes.txt").write_text("mine")
    p = tool("run_experiment", "--map-image", jpg, "--tracking-image", jpg, "--resolution", "0.026",
             "--trajectory", "wide_passage", "--repetitions", "1", "--out", results, "--overwrite", env=NO_MASTER)
    assert p.returncode == 2 and "canopy_mcl did not write" in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert (results / "notes.txt").read_text() == "mine"


@pytest.fixture
def small_disk(tmp_path):
    """mount(size) -> a tmpfs folder of that many bytes (root only: skipped otherwise)."""
    mounted = []

    def mount(size):
        folder = tmp_path / f"disk{len(mounted)}"
        folder.mkdir()
        if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                                               capture_output=True).returncode != 0:
            pytest.skip("mounting a small tmpfs needs root")
        mounted.append(folder)
        return folder
    yield mount
    for folder in mounted:
        subprocess.run(["umount", str(folder)], capture_output=True)


def test_a_full_disk_leaves_no_map_and_names_the_reason(inputs, tmp_path, small_disk):
    d, jpg = inputs
    p = tool("build_canopy_map", jpg, "--resolution", "0.026", "--out", tmp_path / "full" / "map", env=NO_MASTER)
    assert p.returncode == 0, p.stderr
    pgm = os.path.getsize(tmp_path / "full" / "map.pgm")
    for size, preview in ((pgm // 2, False), (pgm + 64 * 1024, True)):   # the map does not fit; the preview does not
        disk = small_disk(size)
        args = [] if preview else ["--no-preview"]
        p = tool("build_canopy_map", jpg, "--resolution", "0.026", "--out", disk / "map", *args, env=NO_MASTER)
        assert p.returncode == 2 and "No space left on device" in p.stderr and "Traceback" not in p.stderr, p.stderr
        assert os.listdir(disk) == [], (size, os.listdir(disk))   # nothing partial, nothing aside


def test_a_symlink_in_a_campaign_folder_is_not_followed_out_of_it(tmp_path):
    out, elsewhere = tmp_path / "c", tmp_path / "elsewhere"
    elsewhere.mkdir()
    out.mkdir()
    (out / "campaign.yaml").write_text("name: t\n")
    (out / "scenes").symlink_to(elsewhere)
    with pytest.raises(CampaignError, match="leads out of the campaign's folder"):
        runner.scene_dir(str(out), "o_0-1")
    assert runner.scene_dir(str(tmp_path / "fresh"), "o_0-1").endswith("scenes/o_0-1")


def test_a_scan_without_an_angle_increment_is_refused():
    m = np.zeros((200, 200), np.uint8)
    cv2.circle(m, (100, 100), 20, 255, -1)
    loc = _core.Localizer(m, 0.05, {})
    with pytest.raises(ValueError, match="angle_increment is 0 with 360 beams"):
        loc.update((1.0, 1.0, 0.0), np.ones(360, np.float32), -3.14, 0.0, 6.5)
    r = loc.update((1.0, 1.0, 0.0), np.ones(360, np.float32), -3.14, 2 * 3.14159 / 360, 6.5)
    assert r.updated, "the next good scan updates"


@pytest.mark.parametrize("yaml_name, message", [
    ("missing.yaml", "no canopy map: cannot read map YAML {d}/missing.yaml"),
    ("thresholds.yaml", "{d}/thresholds.yaml: free_thresh (0.900000) and occupied_thresh (0.100000)"),
    ("nan_origin.yaml", "{d}/nan_origin.yaml: origin must be three finite numbers [x, y, yaw]"),
    ("negate_yes.yaml", "{d}/negate_yes.yaml: negate is not a 0 or 1: 'yes'"),
], ids=["missing", "free above occupied", "NaN origin", "negate yes"])
def test_a_map_that_cannot_be_loaded_ends_the_launch(inputs, roscore, yaml_name, message):
    # As map_server's: the launch ends with the error instead of a pipeline waiting for a map.
    # (roslaunch itself exits 0 when a required node dies: its behaviour, not ours to change.)
    d, _ = inputs
    p = subprocess.run(["roslaunch", "canopy_mcl", "localization.launch", f"map_yaml:={d}/{yaml_name}"],
                       env=roscore, capture_output=True, text=True, timeout=90)
    assert message.format(d=d) in p.stdout + p.stderr, (p.stdout + p.stderr)[-2000:]
    assert "REQUIRED process [canopy_map" in p.stdout + p.stderr


def test_results_of_an_earlier_version_are_replaced_and_a_user_file_among_them_is_not(tmp_path):
    from canopy_mcl import atomic
    from canopy_mcl.experiments.runner import check_out_dir
    old = tmp_path / "old"   # what write_results writes, without the marker earlier versions did not write
    (old / "canopies").mkdir(parents=True)
    for name in ("metrics.json", "error.png", "trajectory.csv", "canopies/metrics.json", "canopies/repetition_00.csv"):
        (old / name).write_text("{}")
    check_out_dir(old, overwrite=True)
    assert atomic.ours(old)
    (old / atomic.MARKER).unlink()
    (old / "canopies" / "notes.txt").write_text("mine")
    with pytest.raises(atomic.NotOurs, match="canopy_mcl did not write"):
        check_out_dir(old, overwrite=True)
