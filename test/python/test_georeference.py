"""A GeoTIFF's map on the Earth (perception.georeference): the map frame placed in a UTM zone,
kept in the map YAML, and poses converted to the CRS and to WGS 84."""
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "src"))
from canopy_mcl import _core  # noqa: E402
from canopy_mcl.perception.georeference import Georeference, GeoreferenceError, of_geotransform  # noqa: E402
from canopy_mcl.perception.imagery import read_top_view  # noqa: E402

gdal = pytest.importorskip("osgeo.gdal")
pyproj = pytest.importorskip("pyproj")
from osgeo import osr  # noqa: E402


def write_geotiff(path, geotransform, epsg, width=200, height=100):
    ds = gdal.GetDriverByName("GTiff").Create(str(path), width, height, 3, gdal.GDT_Byte)
    ds.SetGeoTransform(geotransform)
    srs = osr.SpatialReference()
    srs.ImportFromEPSG(epsg)
    ds.SetProjection(srs.ExportToWkt())
    rng = np.random.default_rng(1)
    for b in range(3):
        ds.GetRasterBand(b + 1).WriteArray(rng.integers(0, 255, (height, width), dtype=np.uint8))
    ds = None
    return str(path)


def test_a_utm_geotiff_keeps_its_zone_and_its_bottom_left_corner_is_the_origin(tmp_path):
    path = write_geotiff(tmp_path / "utm.tif", (601594.8, 0.2, 0, 4568495.6, 0, -0.2), 32633)
    view = read_top_view(path)
    g = view.georeference
    assert g.crs == "EPSG:32633"
    assert g.easting == pytest.approx(601594.8) and g.northing == pytest.approx(4568495.6 - 100 * 0.2)
    assert g.yaw == pytest.approx(0, abs=1e-12)
    # a map point -> UTM -> WGS 84 agrees with pyproj's own conversion of the UTM point
    e, n = g.to_crs(12.3, 4.5)
    assert (e, n) == pytest.approx((601594.8 + 12.3, 4568475.6 + 4.5))
    lat, lon = g.to_wgs84(12.3, 4.5)
    lon2, lat2 = pyproj.Transformer.from_crs("EPSG:32633", "EPSG:4326", always_xy=True).transform(e, n)
    assert (lat, lon) == pytest.approx((lat2, lon2), abs=1e-10)
    assert g.from_wgs84(lat, lon) == pytest.approx((12.3, 4.5), abs=1e-6)


def test_a_rotated_geotransform_turns_the_map_frame():
    a = 0.3   # the image's columns 0.3 rad counter-clockwise from east
    r = 0.2
    gt = (500000.0, r * math.cos(a), r * math.sin(a), 4500000.0, r * math.sin(a), -r * math.cos(a))
    srs = osr.SpatialReference()
    srs.ImportFromEPSG(32633)
    g = of_geotransform(srs.ExportToWkt(), gt, 200, 100)
    assert g.yaw == pytest.approx(a)
    # the map's x axis runs along the image's bottom edge: 200 px of 0.2 m
    e, n = g.to_crs(40.0, 0.0)
    assert math.hypot(e - g.easting, n - g.northing) == pytest.approx(40.0)


def test_a_web_mercator_image_goes_to_the_utm_zone_of_its_centre(tmp_path):
    # geosam2's kind: Web Mercator at latitude 38.5, whose units are not ground metres
    path = write_geotiff(tmp_path / "merc.tif", (-13545689.6, 0.2984, 0, 4650984.6, 0, -0.2988), 3857, 480, 480)
    view = read_top_view(path)
    g = view.georeference
    assert g.crs == "EPSG:32610"
    # the map's metres (the file's scale on the ground) are the zone's metres, to its scale factor
    width_m = 480 * view.resolution
    e, n = g.to_crs(width_m, 0.0)
    bottom_edge = math.hypot(e - g.easting, n - g.northing)
    assert bottom_edge == pytest.approx(width_m, rel=2e-3)
    # the image's bottom-left corner, through pyproj directly
    lon, lat = pyproj.Transformer.from_crs("EPSG:3857", "EPSG:4326", always_xy=True).transform(
        -13545689.6, 4650984.6 - 480 * 0.2988)
    assert g.to_wgs84(0.0, 0.0) == pytest.approx((lat, lon), abs=1e-9)


def test_a_south_up_geotransform_has_no_georeference_and_says_why(tmp_path):
    path = write_geotiff(tmp_path / "south.tif", (601594.8, 0.2, 0, 4568495.6, 0, 0.2), 32633)
    view = read_top_view(path)
    assert view.georeference is None
    assert "mirrors" in view.georeference_note
    with pytest.raises(GeoreferenceError, match="mirrors"):
        of_geotransform(osr.SpatialReference(wkt=gdal.Open(path).GetProjection()).ExportToWkt(),
                        (601594.8, 0.2, 0, 4568495.6, 0, 0.2), 200, 100)


def test_the_map_yaml_keeps_the_georeference(tmp_path):
    g = Georeference("EPSG:32633", 601594.8, 4568241.2, 0.01)
    mask = np.zeros((100, 120), np.uint8)
    mask[40:60, 50:70] = 255
    prefix = str(tmp_path / "map")
    _core.build_canopy_map(mask, 0.2, prefix, georeference=g.as_dict())
    loaded = _core.load_canopy_map(prefix + ".yaml")
    back = Georeference.from_dict(loaded["georeference"])
    assert back.crs == g.crs
    assert (back.easting, back.northing, back.yaw) == pytest.approx((g.easting, g.northing, g.yaw), abs=1e-6)
    # without one the YAML has none
    _core.build_canopy_map(mask, 0.2, prefix)
    assert _core.load_canopy_map(prefix + ".yaml")["georeference"] is None


def test_a_malformed_georeference_is_refused_naming_it(tmp_path):
    with pytest.raises(GeoreferenceError, match="unknown CRS"):
        Georeference.from_dict({"crs": "EPSG:999999", "easting": 1, "northing": 2})
    with pytest.raises(GeoreferenceError, match="needs crs"):
        Georeference.from_dict({"crs": "EPSG:32633"})
    mask = np.zeros((50, 50), np.uint8)
    mask[20:30, 20:30] = 255
    prefix = str(tmp_path / "bad")
    _core.build_canopy_map(mask, 0.2, prefix)
    with open(prefix + ".yaml", "a") as f:
        f.write("georeference:\n  crs: EPSG:32633\n  easting: .nan\n  northing: 1\n")
    with pytest.raises(ValueError, match="georeference"):
        _core.load_canopy_map(prefix + ".yaml")


def _geotiff_of(image_path, out, resolution, corner=(601000.0, 4569000.0)):
    """The synthetic orchard's snapshot as a north-up GeoTIFF in UTM 33N, its top-left corner at `corner`."""
    import cv2
    bgr = cv2.imread(image_path)
    h, w = bgr.shape[:2]
    ds = gdal.GetDriverByName("GTiff").Create(str(out), w, h, 3, gdal.GDT_Byte)
    ds.SetGeoTransform((corner[0], resolution, 0, corner[1], 0, -resolution))
    srs = osr.SpatialReference()
    srs.ImportFromEPSG(32633)
    ds.SetProjection(srs.ExportToWkt())
    for b, c in enumerate((2, 1, 0)):   # RGB bands from BGR
        ds.GetRasterBand(b + 1).WriteArray(bgr[:, :, c])
    ds = None
    return str(out), h


def test_run_experiment_takes_an_rtk_track_in_wgs84_and_writes_its_tracks_as_geojson(default_orchard, tmp_path):
    import json
    import shutil
    import subprocess

    import pandas as pd
    folder, gt = default_orchard
    res = gt["resolution"]
    map_tif, h = _geotiff_of(os.path.join(folder, gt["snapshots"][0]["image"]), tmp_path / "map.tif", res)
    trk_tif, _ = _geotiff_of(os.path.join(folder, gt["snapshots"][1]["image"]), tmp_path / "trk.tif", res)
    script = os.path.join(os.path.dirname(__file__), "..", "..", "scripts", "run_experiment")

    def run(*args):
        p = subprocess.run(["/usr/bin/python3", script, "--map-image", map_tif, "--tracking-image", trk_tif,
                            "--repetitions", "1", "--instance", "canopies", *map(str, args)],
                           capture_output=True, text=True, timeout=600)
        assert p.returncode == 0, p.stderr
        return p
    run("--trajectory", "narrow_passage", "--out", tmp_path / "planned")
    planned = pd.read_csv(tmp_path / "planned" / "trajectory.csv")
    # the same track as an RTK receiver would give it: longitude, latitude (yaw from grid east)
    to_wgs84 = pyproj.Transformer.from_crs("EPSG:32633", "EPSG:4326", always_xy=True)
    lon, lat = to_wgs84.transform(601000.0 + planned["x"], 4569000.0 - h * res + planned["y"])
    track = tmp_path / "rtk.csv"
    pd.DataFrame({"t": planned["t"], "x": lon, "y": lat, "yaw": planned["yaw"]}).to_csv(track, index=False)
    run("--trajectory-csv", track, "--trajectory-crs", "EPSG:4326", "--out", tmp_path / "rtk")
    placed = pd.read_csv(tmp_path / "rtk" / "trajectory.csv")
    np.testing.assert_allclose(placed[["x", "y"]], planned[["x", "y"]], atol=1e-3)
    np.testing.assert_allclose(placed["yaw"], planned["yaw"], atol=1e-9)
    # the tracks: a truth and an estimate line, the truth starting where the track does
    tracks = json.loads((tmp_path / "rtk" / "tracks.geojson").read_text())
    lines = {f["properties"]["track"]: f["geometry"]["coordinates"] for f in tracks["features"]}
    assert set(lines) == {"truth", "estimate"}
    assert lines["truth"][0] == pytest.approx([lon[0], lat[0]], abs=1e-7)
    if shutil.which("ogrinfo"):
        info = subprocess.run(["ogrinfo", "-so", "-al", str(tmp_path / "rtk" / "tracks.geojson")],
                              capture_output=True, text=True)
        assert info.returncode == 0 and "Feature Count: 2" in info.stdout, info.stdout + info.stderr


def test_bag_metrics_scores_a_navsatfix_ground_truth_through_the_maps_georeference(default_orchard, tmp_path):
    import json
    import subprocess

    import rosbag
    from geometry_msgs.msg import PoseWithCovarianceStamped
    folder, gt = default_orchard
    res = gt["resolution"]
    map_tif, _ = _geotiff_of(os.path.join(folder, gt["snapshots"][0]["image"]), tmp_path / "map.tif", res)
    scripts = os.path.join(os.path.dirname(__file__), "..", "..", "scripts")

    def tool(name, *args):
        return subprocess.run(["/usr/bin/python3", os.path.join(scripts, name), *map(str, args)],
                              capture_output=True, text=True, timeout=600)
    # 20 s of a passage; the map image as the stream (aligned): only the truth matters here
    rtk = tmp_path / "route.csv"
    with open(rtk, "w") as f:
        f.write("t,x,y,yaw\n")
        for k in range(200):
            f.write(f"{k / 10:.1f},{10 + 0.1 * k:.3f},20.0,0.0\n")
    flight = tmp_path / "flight.bag"
    p = tool("record_flight", "--map-image", map_tif, "--tracking-image", map_tif, "--registration", "none",
             "--trajectory-csv", rtk, "--rate", 10, "--frame-rate", 1, "--out", flight)
    assert p.returncode == 0, p.stderr
    assert "/ground_truth_fix" in p.stdout
    # a localizer 0.3 m east of the truth at every step
    result = tmp_path / "result.bag"
    with rosbag.Bag(str(flight)) as bag, rosbag.Bag(str(result), "w") as out:
        for topic, msg, t in bag.read_messages(topics=["/ground_truth", "/ground_truth_fix"]):
            if topic == "/ground_truth_fix":
                out.write(topic, msg, t)
            else:
                pose = PoseWithCovarianceStamped(header=msg.header)
                pose.pose.pose = msg.pose
                pose.pose.pose.position.x += 0.3
                pose.pose.covariance = [0.01 if i in (0, 7, 35) else 0.0 for i in range(36)]
                out.write("/amcl_pose", pose, t)
    p = tool("bag_metrics", result, "--truth-topic", "/ground_truth_fix", "--out", tmp_path / "nomap")
    assert p.returncode == 2 and "give --map" in p.stderr
    p = tool("bag_metrics", result, "--truth-topic", "/ground_truth_fix", "--map", map_tif, "--out", tmp_path / "m")
    assert p.returncode == 0, p.stderr
    m = json.loads((tmp_path / "m" / "metrics.json").read_text())["canopies"]
    assert m["error_after_settling"] == pytest.approx(0.3, abs=0.01)
    tracks = json.loads((tmp_path / "m" / "tracks.geojson").read_text())
    assert {f["properties"]["track"] for f in tracks["features"]} == {"truth", "estimate"}


def test_the_map_node_serves_a_map_yaml_with_its_origin_and_georeference(tmp_path):
    from canopy_mcl.ros.canopy_map_server import load_grid
    g = Georeference("EPSG:32633", 601594.8, 4568241.2, 0.0)
    mask = np.zeros((100, 120), np.uint8)
    mask[40:60, 50:70] = 255
    prefix = str(tmp_path / "map")
    built = _core.build_canopy_map(mask, 0.2, prefix, georeference=g.as_dict())
    text = open(prefix + ".yaml").read().replace("origin: [0, 0, 0]", "origin: [1.5, -2, 0.25]")
    open(prefix + ".yaml", "w").write(text)
    grid, georeference, line = load_grid(prefix + ".yaml", "map")
    assert (grid.info.width, grid.info.height) == (120, 100) and grid.info.resolution == pytest.approx(0.2)
    o = grid.info.origin
    assert (o.position.x, o.position.y) == (1.5, -2.0)
    assert 2 * np.arctan2(o.orientation.z, o.orientation.w) == pytest.approx(0.25)
    assert list(grid.data) == _core.occupancy_data(built["image"]).tolist()
    assert georeference.crs == "EPSG:32633" and georeference.easting == pytest.approx(601594.8)
    assert "120 x 100 cells" in line
