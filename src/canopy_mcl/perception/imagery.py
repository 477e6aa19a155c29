"""Reading top-view images: pixels as BGR, the area they really cover, and the ground scale a
GeoTIFF carries.

GeoTIFFs (and anything else GDAL opens with a georeference) are read with Debian's GDAL
bindings: the valid area from the alpha band or the nodata value, the metres per pixel from the
geotransform and the CRS. Other images are read with OpenCV and carry neither; the core still
finds white or black no-data fill in any image (valid_area.h).
"""
import math
import os
from dataclasses import dataclass
from typing import Optional

import cv2
import numpy as np

from canopy_mcl.perception.georeference import Georeference, GeoreferenceError, of_dataset


class ImageError(ValueError):
    """An image cannot be read, or its scale cannot be known: the message names the file."""


@dataclass
class TopView:
    path: str
    bgr: np.ndarray                    # (H, W, 3) uint8
    valid: Optional[np.ndarray] = None  # (H, W) uint8, 255 = covered; None: the whole image
    resolution: Optional[float] = None  # ground metres per pixel, from the georeference
    scale_source: str = ""              # how the resolution was found (for messages)
    georeference: Optional[Georeference] = None  # the map frame in a UTM zone (GeoTIFFs)
    georeference_note: str = ""         # why a georeferenced file has none here


# WGS 84 ellipsoid: metres per degree of latitude and longitude at latitude phi (the series of
# the US National Geospatial-Intelligence Agency, accurate to centimetres).
def metres_per_degree(latitude_deg):
    phi = math.radians(latitude_deg)
    lat = 111132.92 - 559.82 * math.cos(2 * phi) + 1.175 * math.cos(4 * phi) - 0.0023 * math.cos(6 * phi)
    lon = 111412.84 * math.cos(phi) - 93.5 * math.cos(3 * phi) + 0.118 * math.cos(5 * phi)
    return lat, lon


def _centre_latitude(dataset, srs):
    from osgeo import osr
    gt = dataset.GetGeoTransform()
    cx, cy = dataset.RasterXSize / 2.0, dataset.RasterYSize / 2.0
    x, y = gt[0] + cx * gt[1] + cy * gt[2], gt[3] + cx * gt[4] + cy * gt[5]
    wgs84 = osr.SpatialReference()
    wgs84.ImportFromEPSG(4326)
    wgs84.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
    srs = srs.Clone()
    srs.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
    lon, lat, _ = osr.CoordinateTransformation(srs, wgs84).TransformPoint(x, y)
    return lat


SQUARE_TOLERANCE = 0.02        # pixels this close to square (and axes to perpendicular) are square
MAX_DEGREES_PER_PIXEL = 0.01   # about a kilometre: no top view of an orchard is that coarse


def ground_resolution(dataset):
    """(metres per pixel, description) of a GDAL dataset, or ImageError saying why there is no
    usable scale. Projected CRSs in linear units (metres, feet, ...) are taken as ground metres,
    except Web Mercator (EPSG:3857 and its aliases), whose units shrink by cos(latitude) on the
    ground; geographic CRSs (degrees) are converted at the image's central latitude."""
    from osgeo import osr
    name = dataset.GetDescription()
    gt = dataset.GetGeoTransform(can_return_null=True)
    wkt = dataset.GetProjection()
    if gt is None or not wkt:
        raise ImageError(f"{name}: no georeference (geotransform and CRS) in the file")
    srs = osr.SpatialReference(wkt=wkt)
    px_x, px_y = math.hypot(gt[1], gt[4]), math.hypot(gt[2], gt[5])
    if not (px_x > 0 and px_y > 0):
        raise ImageError(f"{name}: the geotransform has a zero pixel size")
    # the maps are of square pixels: a sheared or stretched grid has no one scale
    if abs(gt[1] * gt[2] + gt[4] * gt[5]) > SQUARE_TOLERANCE * px_x * px_y:
        raise ImageError(f"{name}: the geotransform is sheared (its pixel axes are not perpendicular): resample it "
                         "onto a north-up grid first (gdalwarp)")
    if abs(px_x / px_y - 1) > SQUARE_TOLERANCE:
        raise ImageError(f"{name}: its pixels are not square ({px_x:.4g} x {px_y:.4g} CRS units): resample it "
                         f"first (gdalwarp -tr {min(px_x, px_y):.4g} {min(px_x, px_y):.4g})")
    crs = srs.GetName() or "unnamed CRS"
    if srs.IsGeographic():
        degrees = max(px_x, px_y) * srs.GetAngularUnits() * 180.0 / math.pi
        if degrees > MAX_DEGREES_PER_PIXEL:
            raise ImageError(f"{name}: its CRS ({crs}) is geographic, but its pixels would be {degrees:.3g} degrees "
                             "wide (kilometres): are the geotransform's numbers metres of another CRS?")
        lat = _centre_latitude(dataset, srs)
        m_lat, m_lon = metres_per_degree(lat)
        unit = srs.GetAngularUnits() * 180.0 / math.pi     # degrees per CRS unit
        return (math.sqrt(px_x * m_lon * px_y * m_lat) * unit,
                f"{crs}, {px_x:.3g} x {px_y:.3g} degrees at latitude {lat:.2f}")
    if srs.IsProjected():
        unit = srs.GetLinearUnits()                         # metres per CRS unit
        size = math.sqrt(px_x * px_y) * unit
        projection = (srs.GetAttrValue("PROJECTION") or "").lower()
        mercator = "pseudo" in crs.lower() or "web mercator" in crs.lower() or \
            srs.GetAuthorityCode(None) in ("3857", "900913", "3785") or "popular_visualisation" in projection
        if mercator:
            lat = _centre_latitude(dataset, srs)
            return (size * math.cos(math.radians(lat)),
                    f"{crs}, {px_x:.4g} units at latitude {lat:.2f} (x cos(latitude))")
        return size, f"{crs}, {px_x:.4g} {srs.GetLinearUnitsName() or 'units'}"
    raise ImageError(f"{name}: its CRS ({crs}) is neither projected nor geographic: no ground scale")


def _to_uint8(bands, valid):
    """Colour bands as uint8: 8-bit as they are; deeper data (12- or 16-bit cameras, float
    reflectance) scaled by one factor for all bands, from 0 to the 99.9th percentile of the valid
    pixels, so that the bands keep their ratios (the vegetation index weighs green against red)
    and no-data values do not stretch the scale."""
    if all(b.dtype == np.uint8 for b in bands):
        return bands
    # The scale from a sample in the bands' own type (a 100 MP orthophoto in float64 copies
    # would take gigabytes); the bands then converted one at a time.
    inside = [b[valid] for b in bands]
    sample = np.concatenate([i[::max(1, i.size // 200000)] for i in inside])
    if sample.dtype.kind == "f":
        sample = sample[np.isfinite(sample)]
    if not sample.size:
        return [np.zeros(b.shape, np.uint8) for b in bands]
    if sample.dtype.kind in "iu" and all(i.min() >= 0 and i.max() <= 255 for i in inside):
        top = 255.0   # 8-bit values stored in a wider type
    else:
        top = max(float(np.percentile(sample, 99.9)), 1e-12)
    del inside, sample   # before the float copies
    out = []
    for b in bands:
        scaled = b.astype(np.float32) * np.float32(255.0 / top)
        out.append(np.clip(np.nan_to_num(scaled, nan=0.0, posinf=0.0, neginf=0.0), 0, 255).round().astype(np.uint8))
    return out


GEOREFERENCED_SUFFIXES = (".tif", ".tiff", ".vrt", ".jp2", ".img")   # read with GDAL, for their georeference

# Images larger than this are refused from their header, before any pixel is decoded (a small
# file can claim gigapixels). CANOPY_MCL_MAX_PIXELS raises it.
DEFAULT_MAX_PIXELS = 400_000_000


def max_pixels():
    raw = os.environ.get("CANOPY_MCL_MAX_PIXELS", "")
    try:
        value = int(float(raw)) if raw else DEFAULT_MAX_PIXELS
    except ValueError:
        raise ImageError(f"CANOPY_MCL_MAX_PIXELS must be a number of pixels, got '{raw}'") from None
    return value if value > 0 else DEFAULT_MAX_PIXELS


def check_pixel_budget(path, width, height):
    """ImageError when width x height is over max_pixels(), naming both and how to raise it."""
    budget = max_pixels()
    if width * height > budget:
        raise ImageError(f"{path}: {width} x {height} px ({width * height / 1e6:.0f} Mpx) is over the "
                         f"{budget / 1e6:.0f} Mpx limit (set CANOPY_MCL_MAX_PIXELS to read larger images)")


def _open_with_gdal(path):
    """The GDAL dataset of `path`, or None when it carries no georeference GDAL can read: only
    the suffixes in GEOREFERENCED_SUFFIXES are tried, other images are OpenCV's."""
    if not path.lower().endswith(GEOREFERENCED_SUFFIXES):
        return None
    from osgeo import gdal
    gdal.UseExceptions()
    try:
        return gdal.Open(path)
    except RuntimeError:
        return None


def _read_with_gdal(path):
    from osgeo import gdal
    ds = _open_with_gdal(path)
    if ds is None or ds.RasterCount < 1:
        return None
    if ds.GetGeoTransform(can_return_null=True) is None and not ds.GetProjection():
        return None   # a plain image: OpenCV reads it the same way
    check_pixel_budget(path, ds.RasterXSize, ds.RasterYSize)
    valid = np.ones((ds.RasterYSize, ds.RasterXSize), bool)
    first, pixels = ds.GetRasterBand(1), ds
    try:
        if first.GetColorTable() is not None:   # indices into a colour table: GDAL expands them
            if first.GetNoDataValue() is not None:
                valid &= first.ReadAsArray() != first.GetNoDataValue()
            if first.GetMaskFlags() & gdal.GMF_PER_DATASET:   # the expansion's alpha does not carry it
                valid &= first.GetMaskBand().ReadAsArray() > 0
            pixels = gdal.Translate("", ds, format="MEM", rgbExpand="rgba")
        bands = [pixels.GetRasterBand(i + 1) for i in range(pixels.RasterCount)]
        data = [b.ReadAsArray() for b in bands]
    except RuntimeError as e:
        raise ImageError(f"{path}: cannot read its pixels ({e})") from None
    interp = [gdal.GetColorInterpretationName(b.GetColorInterpretation()).lower() for b in bands]
    colour = {k: i for i, k in enumerate(interp) if k in ("red", "green", "blue")}
    if len(colour) == 3:
        order = [colour["blue"], colour["green"], colour["red"]]
    elif len(data) == 3 or (len(data) == 4 and interp[3] == "alpha"):
        order = [2, 1, 0]   # untagged bands in the usual order: red, green, blue
    else:   # a grey band, or more bands than colours (near-infrared first?): which are the colours?
        raise ImageError(f"{path}: {len(data)} band(s) ({', '.join(interp)}) without red, green and blue among them: "
                         "the canopy extraction weighs colours; tag the bands' colour interpretation "
                         "(gdal_edit.py -colorinterp_N red|green|blue) or export an RGB image")
    if "alpha" in interp:
        valid &= data[interp.index("alpha")] > 0
    nodata = [b.GetNoDataValue() for b in bands]
    used = sorted(set(order))
    if all(nodata[i] is not None for i in used):
        # no-data where every colour band holds its nodata value
        valid &= ~np.logical_and.reduce([np.isnan(data[i]) if math.isnan(nodata[i]) else data[i] == nodata[i]
                                         for i in used])
    for i in used:
        if data[i].dtype.kind == "f":
            valid &= np.isfinite(data[i])
    mask_flags = [b.GetMaskFlags() for b in bands]
    if any(f & gdal.GMF_PER_DATASET for f in mask_flags) and "alpha" not in interp:
        valid &= bands[0].GetMaskBand().ReadAsArray() > 0
    bgr = np.dstack(_to_uint8([data[i] for i in order], valid))
    try:
        resolution, how = ground_resolution(ds)
        source = f"{how} -> {resolution:.4g} m/px"
    except ImageError as e:
        resolution, source = None, str(e)
    georeference, note = None, ""
    try:
        georeference = of_dataset(ds)
    except GeoreferenceError as e:
        note = str(e)
    return TopView(path=path, bgr=np.ascontiguousarray(bgr),
                   valid=None if valid.all() else valid.astype(np.uint8) * 255,
                   resolution=resolution, scale_source=source, georeference=georeference, georeference_note=note)


def not_a_file(path):
    """Why `path` is not a regular file to read, in words."""
    if not os.path.lexists(path):
        return "no such file"
    if os.path.islink(path) and not os.path.exists(path):
        try:
            os.stat(path)
        except OSError as e:
            return f"a symlink that leads nowhere ({e.strerror})"
    if os.path.isdir(path):
        return "is a folder, not an image file"
    return "is not a regular file (a FIFO, socket or device): give an image file"


def _check_complete(path):
    """ImageError when the file is cut short or corrupt. OpenCV decodes what is there of a
    truncated JPEG (libjpeg only warns, "Premature end of JPEG file") and leaves the rest of the
    image uniform, which would become free space in a map; Pillow's full decode refuses it. A
    format Pillow does not know is left to OpenCV."""
    from PIL import Image, UnidentifiedImageError
    Image.MAX_IMAGE_PIXELS = None   # the budget below, from the header, instead of Pillow's warning
    try:
        with Image.open(path) as im:
            check_pixel_budget(path, *im.size)
            im.load()
    except UnidentifiedImageError:
        return
    except (OSError, SyntaxError, ValueError) as e:
        raise ImageError(f"{path}: the file is truncated or corrupt ({e})") from None


def read_top_view(path) -> TopView:
    """The image at `path` (any format OpenCV or GDAL reads); ImageError names the problem."""
    if not os.path.isfile(path):
        raise ImageError(f"{path}: {not_a_file(path)}")
    view = _read_with_gdal(path)
    if view is None:
        _check_complete(path)
        bgr = cv2.imread(path, cv2.IMREAD_COLOR)
        if bgr is None or bgr.size == 0:
            raise ImageError(f"{path}: not a readable image (neither OpenCV nor GDAL could decode it)")
        valid = None
        raw = cv2.imread(path, cv2.IMREAD_UNCHANGED)
        if raw is not None and raw.ndim == 3 and raw.shape[2] == 4:   # PNG with an alpha channel
            alpha = raw[:, :, 3]
            if (alpha == 0).any():
                valid = (alpha > 0).astype(np.uint8) * 255
        view = TopView(path=path, bgr=bgr, valid=valid, scale_source=f"{path}: no georeference")
    return view


def file_resolution(path):
    """(metres per pixel, how it was found) from a file's georeference, without reading its
    pixels; ImageError when it has none or it gives no ground scale."""
    if not path.lower().endswith(GEOREFERENCED_SUFFIXES):   # as read_top_view: other images carry none
        raise ImageError(f"{path}: no georeference (only {', '.join(GEOREFERENCED_SUFFIXES)} files carry one here)")
    ds = _open_with_gdal(path)
    if ds is None:
        raise ImageError(f"{path}: no georeference (GDAL cannot open it)")
    resolution, how = ground_resolution(ds)
    return resolution, f"read from the file ({how} -> {resolution:.4g} m/px)"


TOOL_SCALE_NAMES = ("--resolution", "--row-spacing", "--tree-spacing")


def resolution_of(view: TopView, given=None, names=TOOL_SCALE_NAMES):
    """(metres per pixel, how it was found): `given` when set, else the image's georeference;
    ImageError when neither is there, saying how to give one (`names`: the options or
    parameters that give the scale, the resolution's and the two spacings')."""
    if given is not None:
        if not (given > 0 and math.isfinite(given)):
            raise ImageError(f"{names[0]} must be a positive number of metres per pixel, got {given}")
        return float(given), "given"
    if view.resolution is not None:
        return view.resolution, f"read from the file ({view.scale_source})"
    def value(name, placeholder):  # "--resolution M_PER_PX", "map_resolution:=M_PER_PX"
        return name + ("" if name.endswith("=") else " ") + placeholder
    raise ImageError(f"{view.path}: the image carries no ground scale ({view.scale_source.split(': ', 1)[-1]}); "
                     f"give {value(names[0], 'M_PER_PX')}, or {value(names[1], 'M')} and {value(names[2], 'M')} "
                     "(the orchard's spacings measured on the ground) to calibrate it from the trees")


def scale_of(view: TopView, resolution=None, row_spacing=None, tree_spacing=None, names=TOOL_SCALE_NAMES):
    """(metres per pixel, how it was found) of `view`: `resolution` when given, else calibrated
    from the orchard's row and tree spacings (metres on the ground) when given, else the file's
    georeference; ImageError names what is missing or wrong."""
    if resolution is None and (row_spacing is not None or tree_spacing is not None):
        if row_spacing is None or tree_spacing is None:
            raise ImageError(f"{names[1]} and {names[2]} go together (both measured on the ground, in metres)")
        for name, v in ((names[1], row_spacing), (names[2], tree_spacing)):
            if not (v > 0 and math.isfinite(v)):
                raise ImageError(f"{name} must be a positive number of metres, got {v}")
        from canopy_mcl.perception.calibration import calibrate_scale
        try:
            est = calibrate_scale(view.bgr, row_spacing, tree_spacing, guess=0.1)
        except ValueError as e:
            raise ImageError(f"{view.path}: cannot calibrate the scale from the trees: {e}") from None
        return est["metres_per_pixel"], (f"calibrated from the spacings (rows {est['row_spacing_px']:.0f} px, "
                                         f"trees {est['tree_spacing_px']:.0f} px apart)")
    return resolution_of(view, resolution, names)
