"""Reading top views from GeoTIFFs as orthophoto tools write them (GDAL, in the test's own
folder): the ground scale of each kind of CRS, the valid area from nodata and alpha, deeper
samples and colour tables turned into the BGR the extraction weighs."""
import math

import numpy as np
import pytest

gdal = pytest.importorskip("osgeo.gdal")

from canopy_mcl.perception.imagery import ImageError, read_top_view, resolution_of  # noqa: E402


def orchard_rgb(h=60, w=80):
    """RGB planes of a small scene: soil (R > G) with a green crown (G > R) in the middle."""
    rgb = np.empty((3, h, w), np.uint8)
    rgb[0], rgb[1], rgb[2] = 150, 130, 110
    yy, xx = np.ogrid[:h, :w]
    crown = (yy - h / 2) ** 2 + (xx - w / 2) ** 2 < 15 ** 2
    rgb[0][crown], rgb[1][crown], rgb[2][crown] = 40, 90, 35
    return rgb


def test_a_utm_orthophoto_gives_its_pixel_size_and_its_nodata_is_no_ground(tmp_path, write_geotiff):
    rgb = orchard_rgb()
    rgb[:, :, :10] = 0   # outside the parcel
    path = write_geotiff(tmp_path / "utm.tif", rgb, 32633, (600000.0, 0.2, 0, 4500000.0, 0, -0.2), nodata=0)
    view = read_top_view(path)
    assert view.resolution == pytest.approx(0.2) and "UTM zone 33N" in view.scale_source
    assert view.valid is not None and (view.valid[:, :10] == 0).all() and (view.valid[:, 10:] == 255).all()
    np.testing.assert_array_equal(view.bgr[..., ::-1], np.moveaxis(rgb, 0, -1))   # BGR of the RGB bands
    assert resolution_of(view)[0] == pytest.approx(0.2)


def test_web_mercator_units_shrink_to_ground_metres_at_the_images_latitude(tmp_path, write_geotiff):
    # 0.298 EPSG:3857 units a pixel at latitude 38.5 (geosam2's): 0.298 cos(38.5 deg) on the ground
    lat = 38.5
    y = 6378137.0 * math.log(math.tan(math.pi / 4 + math.radians(lat) / 2))
    path = write_geotiff(tmp_path / "mercator.tif", orchard_rgb(), 3857, (1.0e6, 0.298, 0, y, 0, -0.298))
    view = read_top_view(path)
    assert view.resolution == pytest.approx(0.298 * math.cos(math.radians(lat)), rel=2e-3)
    assert "latitude 38.50" in view.scale_source


def test_a_geographic_crs_is_converted_from_degrees_at_the_images_latitude(tmp_path, write_geotiff):
    # 2e-6 degrees a pixel at latitude 45: 0.222 m north-south, 0.157 m east-west
    path = write_geotiff(tmp_path / "wgs84.tif", orchard_rgb(), 4326, (9.0, 2e-6, 0, 45.0, 0, -2e-6))
    view = read_top_view(path)
    assert view.resolution == pytest.approx(math.sqrt(0.2223 * 0.1574), rel=3e-3)


def test_a_crs_without_ground_scale_asks_for_the_resolution(tmp_path, write_geotiff):
    path = write_geotiff(tmp_path / "geocentric.tif", orchard_rgb(), 4978, (0.0, 1.0, 0, 0.0, 0, -1.0))
    view = read_top_view(path)
    assert view.resolution is None
    with pytest.raises(ImageError, match="--resolution"):
        resolution_of(view)


@pytest.mark.parametrize("epsg, geotransform, reason", [
    (32633, (600000.0, 0.2, 0.05, 4500000.0, 0, -0.2), "the geotransform is sheared"),
    (32633, (600000.0, 0.2, 0, 4500000.0, 0, -0.25), "its pixels are not square (0.2 x 0.25 CRS units)"),
    (4326, (600000.0, 0.2, 0, 4500000.0, 0, -0.2), "is geographic, but its pixels would be 0.2 degrees wide"),
])
def test_a_geotransform_without_one_ground_scale_is_named(tmp_path, write_geotiff, epsg, geotransform, reason):
    view = read_top_view(write_geotiff(tmp_path / "odd.tif", orchard_rgb(), epsg, geotransform))
    assert view.resolution is None and reason in view.scale_source
    with pytest.raises(ImageError, match="carries no ground scale"):
        resolution_of(view)


def test_sixteen_bit_bands_keep_their_ratios_and_nodata_does_not_stretch_them(tmp_path, write_geotiff):
    # A 12-bit camera's values in 16-bit samples, the parcel's outside at 65535: one factor for
    # all bands, so green against red (the vegetation index) is what the 8-bit image shows.
    rgb = orchard_rgb()
    deep = rgb.astype(np.uint16) * 16
    deep[:, :5, :] = 65535
    path = write_geotiff(tmp_path / "deep.tif", deep, 32633, (600000.0, 0.2, 0, 4500000.0, 0, -0.2),
                         dtype=gdal.GDT_UInt16, nodata=65535)
    view = read_top_view(path)
    assert view.valid is not None and (view.valid[:5] == 0).all()
    inside = view.bgr[5:].astype(float)[..., ::-1]            # RGB, valid rows
    original = np.moveaxis(rgb, 0, -1)[5:].astype(float)
    scale = inside / original
    assert np.ptp(scale) < 0.05 and scale.mean() == pytest.approx(255 / 150, rel=0.02)


def test_a_colour_table_is_expanded_and_its_nodata_index_is_no_ground(tmp_path, write_geotiff):
    table = gdal.ColorTable()
    table.SetColorEntry(0, (0, 0, 0, 255))
    table.SetColorEntry(1, (150, 130, 110, 255))
    table.SetColorEntry(2, (40, 90, 35, 255))
    index = np.ones((1, 60, 80), np.uint8)
    index[0, 20:40, 30:50] = 2
    index[0, :, :8] = 0
    path = write_geotiff(tmp_path / "palette.tif", index, 32633, (600000.0, 0.2, 0, 4500000.0, 0, -0.2),
                         nodata=0, interp=[gdal.GCI_PaletteIndex], colour_table=table)
    view = read_top_view(path)
    assert tuple(view.bgr[30, 40]) == (35, 90, 40) and tuple(view.bgr[5, 70]) == (110, 130, 150)
    assert (view.valid[:, :8] == 0).all() and (view.valid[:, 8:] == 255).all()


def test_an_alpha_band_marks_the_valid_area(tmp_path, write_geotiff):
    rgb = orchard_rgb()
    alpha = np.full((1,) + rgb.shape[1:], 255, np.uint8)
    alpha[0, -6:] = 0
    path = write_geotiff(tmp_path / "rgba.tif", np.concatenate([rgb, alpha]), 32633,
                         (600000.0, 0.2, 0, 4500000.0, 0, -0.2),
                         interp=[gdal.GCI_RedBand, gdal.GCI_GreenBand, gdal.GCI_BlueBand, gdal.GCI_AlphaBand])
    view = read_top_view(path)
    assert (view.valid[-6:] == 0).all() and (view.valid[:-6] == 255).all()


def test_float_reflectance_is_scaled_and_its_nan_and_nodata_are_no_ground(tmp_path, write_geotiff):
    rgb = orchard_rgb().astype(np.float32) / 1000.0   # reflectance-like, 0.04-0.15
    rgb[:, :4, :] = np.nan                            # no value at all
    rgb[:, -4:, :] = -1.0                             # the file's nodata value
    rgb[1, 10, 10] = np.inf                           # one broken sample
    path = write_geotiff(tmp_path / "float.tif", rgb, 32633, (600000.0, 0.2, 0, 4500000.0, 0, -0.2),
                         dtype=gdal.GDT_Float32, nodata=-1.0)
    view = read_top_view(path)
    assert (view.valid[:4] == 0).all() and (view.valid[-4:] == 0).all() and view.valid[10, 10] == 0
    inside = view.bgr[4:-4].astype(float)[..., ::-1]
    original = np.moveaxis(orchard_rgb(), 0, -1)[4:-4].astype(float)
    keep = np.ones(inside.shape[:2], bool)
    keep[10 - 4, 10] = False
    scale = inside[keep] / original[keep]
    assert np.ptp(scale) < 0.05 and scale.mean() == pytest.approx(255 / 150, rel=0.02)


def test_eight_bit_values_in_sixteen_bit_samples_are_read_as_they_are(tmp_path, write_geotiff):
    rgb = orchard_rgb()
    path = write_geotiff(tmp_path / "wide.tif", rgb.astype(np.uint16), 32633, (600000.0, 0.2, 0, 4500000.0, 0, -0.2),
                         dtype=gdal.GDT_UInt16)
    np.testing.assert_array_equal(read_top_view(path).bgr[..., ::-1], np.moveaxis(rgb, 0, -1))


def test_a_colour_tables_mask_band_marks_the_valid_area(tmp_path, write_geotiff):
    table = gdal.ColorTable()
    table.SetColorEntry(0, (150, 130, 110, 255))
    table.SetColorEntry(1, (40, 90, 35, 255))
    index = np.zeros((1, 60, 80), np.uint8)
    path = write_geotiff(tmp_path / "masked.tif", index, 32633, (600000.0, 0.2, 0, 4500000.0, 0, -0.2),
                         interp=[gdal.GCI_PaletteIndex], colour_table=table)
    ds = gdal.Open(path, gdal.GA_Update)
    ds.CreateMaskBand(gdal.GMF_PER_DATASET)
    mask = np.full((60, 80), 255, np.uint8)
    mask[:, :8] = 0
    ds.GetRasterBand(1).GetMaskBand().WriteArray(mask)
    ds = None
    view = read_top_view(path)
    assert (view.valid[:, :8] == 0).all() and (view.valid[:, 8:] == 255).all()


def test_bands_that_are_not_named_colours_are_refused_unless_they_are_three(tmp_path, write_geotiff):
    gt = (600000.0, 0.2, 0, 4500000.0, 0, -0.2)
    rgb = orchard_rgb()
    nir_first = np.concatenate([rgb[1:2], rgb])   # four bands without colours (PHOTOMETRIC=MINISBLACK): NIR, R, G, B
    untagged = [gdal.GCI_GrayIndex] + [gdal.GCI_Undefined] * 3
    with pytest.raises(ImageError, match=r"4 band\(s\) \(gray, undefined, undefined, undefined\) without red"):
        read_top_view(write_geotiff(tmp_path / "nir.tif", nir_first, 32633, gt, interp=untagged))
    with pytest.raises(ImageError, match="1 band"):
        read_top_view(write_geotiff(tmp_path / "grey.tif", rgb[:1], 32633, gt))
    tagged = write_geotiff(tmp_path / "tagged.tif", nir_first, 32633, gt,
                           interp=[gdal.GCI_Undefined, gdal.GCI_RedBand, gdal.GCI_GreenBand, gdal.GCI_BlueBand])
    np.testing.assert_array_equal(read_top_view(tagged).bgr[..., ::-1], np.moveaxis(rgb, 0, -1))
    three = read_top_view(write_geotiff(tmp_path / "three.tif", rgb, 32633, gt, interp=untagged[:3]))
    np.testing.assert_array_equal(three.bgr[..., ::-1], np.moveaxis(rgb, 0, -1))   # untagged three: R, G, B
