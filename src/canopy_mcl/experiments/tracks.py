"""Tracks on the Earth: an experiment's truth and estimate per repetition as GeoJSON (RFC 7946:
WGS 84 longitude, latitude), for a map with a georeference; QGIS and GDAL/OGR open it."""
import json

import numpy as np

from canopy_mcl import atomic

# Steps kept per second of a track: a 30 Hz run of 10 repetitions would otherwise be megabytes.
STEPS_PER_SECOND = 5.0
DEGREES = 8   # decimals: about a millimetre


def _line(georeference, times, xy):
    """[[lon, lat], ...] of the finite rows of `xy`, at most STEPS_PER_SECOND per second."""
    keep = np.isfinite(xy).all(axis=1)
    if len(times):
        slot = np.floor(np.asarray(times, float) * STEPS_PER_SECOND)
        first = np.r_[True, slot[1:] != slot[:-1]]
        first[-1] = True
        keep &= first
    lat, lon = georeference.to_wgs84(xy[keep, 0], xy[keep, 1])
    return [[round(float(a), DEGREES), round(float(b), DEGREES)] for a, b in zip(np.atleast_1d(lon), np.atleast_1d(lat))]


def feature_collection(results, georeference):
    """GeoJSON dict: one LineString per repetition and track ("truth", "estimate": the pose a
    robot uses where the run has it, else the held estimate), with instance and repetition."""
    features = []
    for instance, reps in results.items():
        for r in reps:
            run = r.run
            estimate = run.poses if run.poses is not None else run.estimates
            for track, xy in (("truth", run.truth[:, :2]), ("estimate", np.asarray(estimate)[:, :2])):
                coordinates = _line(georeference, run.times, np.asarray(xy, float))
                if len(coordinates) < 2:
                    continue
                features.append({"type": "Feature",
                                 "properties": {"instance": instance, "repetition": int(r.repetition), "track": track},
                                 "geometry": {"type": "LineString", "coordinates": coordinates}})
    return {"type": "FeatureCollection", "name": "tracks", "features": features}


def write_geojson(path, results, georeference):
    """feature_collection as compact JSON (indentation would double a long run's file)."""
    text = json.dumps(feature_collection(results, georeference), separators=(",", ":"), allow_nan=False)

    def writer(tmp):
        with open(tmp, "w") as f:
            f.write(text)
    atomic.write(path, writer)
