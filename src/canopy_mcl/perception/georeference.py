"""Where a map lies on the Earth: the map frame placed in a UTM zone (REP 105's utm -> map).

A map built from a GeoTIFF keeps its georeference: the easting and northing of the map frame's
origin (the image's bottom-left corner) in a UTM zone, and the angle of the map's x axis from
grid east. A GeoTIFF in a UTM zone keeps its own CRS (any datum); any other CRS (geographic,
Web Mercator, a national grid) goes to the WGS 84 UTM zone of the image's centre, so that the
map -> UTM transform is rigid (a rotation and a translation), as tf needs. The projections are
pyproj's. Map metres and UTM metres differ by the zone's scale factor (at most 0.1 % inside a
zone), which this ignores.
"""
import functools
import math
from dataclasses import asdict, dataclass
from typing import Optional

import numpy as np


class GeoreferenceError(ValueError):
    """A georeference that cannot place the map: the message says why."""


@dataclass(frozen=True)
class Georeference:
    crs: str          # a UTM zone's CRS, "EPSG:32633"
    easting: float    # the map frame's origin in it (m)
    northing: float
    yaw: float        # the map's x axis from grid east, counter-clockwise (rad)

    def as_dict(self):
        return asdict(self)

    @staticmethod
    def from_dict(d) -> "Georeference":
        """From a map YAML's `georeference` block (or as_dict); GeoreferenceError when malformed."""
        try:
            g = Georeference(str(d["crs"]), float(d["easting"]), float(d["northing"]), float(d.get("yaw", 0.0)))
        except (KeyError, TypeError, ValueError) as e:
            raise GeoreferenceError(f"georeference needs crs, easting, northing (and yaw): {e}") from None
        if not all(math.isfinite(v) for v in (g.easting, g.northing, g.yaw)):
            raise GeoreferenceError("georeference: easting, northing and yaw must be finite")
        _crs(g.crs)
        return g

    def to_crs(self, x, y):
        """Map coordinates (m) -> (easting, northing) in self.crs."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return self.easting + c * x - s * y, self.northing + s * x + c * y

    def from_crs(self, easting, northing):
        """(easting, northing) in self.crs -> map coordinates (m)."""
        dx, dy = np.asarray(easting, float) - self.easting, np.asarray(northing, float) - self.northing
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return c * dx + s * dy, -s * dx + c * dy

    def to_other(self, crs, x, y):
        """Map coordinates (m) -> coordinates in `crs` (any CRS pyproj knows; easting or
        longitude first)."""
        return _transformer(self.crs, crs).transform(*self.to_crs(x, y))

    def from_other(self, crs, a, b):
        """Coordinates in `crs` (easting or longitude first) -> map coordinates (m)."""
        return self.from_crs(*_transformer(crs, self.crs).transform(a, b))

    def to_wgs84(self, x, y):
        """Map coordinates (m) -> (latitude, longitude) in degrees."""
        lon, lat = self.to_other("EPSG:4326", x, y)
        return lat, lon

    def from_wgs84(self, latitude, longitude):
        """(latitude, longitude) in degrees -> map coordinates (m)."""
        return self.from_other("EPSG:4326", longitude, latitude)

    def heading_to_grid(self, yaw):
        """A heading in the map frame -> from grid east in self.crs (rad)."""
        return yaw + self.yaw

    def heading_from_grid(self, yaw):
        """A heading from grid east (self.crs's, or any grid's to within its convergence) -> the
        map frame's (rad)."""
        return yaw - self.yaw


def _crs(text):
    import pyproj
    try:
        return pyproj.CRS.from_user_input(text)
    except pyproj.exceptions.CRSError as e:
        raise GeoreferenceError(f"georeference: unknown CRS {text!r} ({e})") from None


@functools.lru_cache(maxsize=32)
def _transformer(source, target):
    import pyproj
    return pyproj.Transformer.from_crs(_crs(source), _crs(target), always_xy=True)


def _utm_of(crs, lon, lat):
    """The CRS to place the map in: `crs` itself when it is a UTM zone, else the WGS 84 UTM zone
    at (lon, lat)."""
    import pyproj
    from pyproj.aoi import AreaOfInterest
    from pyproj.database import query_utm_crs_info
    if crs.is_projected and crs.utm_zone:
        epsg = crs.to_epsg()
        return f"EPSG:{epsg}" if epsg else crs.to_wkt()
    found = query_utm_crs_info(datum_name="WGS 84", area_of_interest=AreaOfInterest(lon, lat, lon, lat))
    if not found:
        raise GeoreferenceError(f"no UTM zone at longitude {lon:.4f}, latitude {lat:.4f}")
    return f"{found[0].auth_name}:{found[0].code}"


def of_geotransform(wkt, geotransform, width, height) -> Georeference:
    """The map frame of an image (its bottom-left corner, x along its bottom edge, y up its left
    edge) from its CRS (WKT) and GDAL geotransform; GeoreferenceError when it cannot be placed (a
    mirrored geotransform: no rigid transform to the Earth)."""
    import pyproj
    source = _crs(wkt)
    gt = geotransform

    def at(col, row):
        return gt[0] + col * gt[1] + row * gt[2], gt[3] + col * gt[4] + row * gt[5]

    to_wgs84 = pyproj.Transformer.from_crs(source, "EPSG:4326", always_xy=True)
    lon, lat = to_wgs84.transform(*at(width / 2, height / 2))
    utm = _utm_of(source, lon, lat)
    to_utm = pyproj.Transformer.from_crs(source, _crs(utm), always_xy=True)
    (e0, n0), (e1, n1), (e2, n2) = (to_utm.transform(*at(c, r)) for c, r in ((0, height), (width, height), (0, 0)))
    if not all(math.isfinite(v) for v in (e0, n0, e1, n1, e2, n2)):
        raise GeoreferenceError("the image's corners do not project into a UTM zone")
    if (e1 - e0) * (n2 - n0) - (n1 - n0) * (e2 - e0) <= 0:
        raise GeoreferenceError("the geotransform mirrors the image (rows running north or columns west): "
                                "no rigid transform places the map on the Earth")
    return Georeference(utm, float(e0), float(n0), float(math.atan2(n1 - n0, e1 - e0)))


def of_dataset(dataset) -> Optional[Georeference]:
    """A GDAL dataset's georeference; None when it has no geotransform or CRS."""
    gt = dataset.GetGeoTransform(can_return_null=True)
    wkt = dataset.GetProjection()
    if gt is None or not wkt:
        return None
    return of_geotransform(wkt, gt, dataset.RasterXSize, dataset.RasterYSize)
