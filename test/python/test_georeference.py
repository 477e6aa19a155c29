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
