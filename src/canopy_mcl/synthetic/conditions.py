"""Snapshot conditions: when a UAV snapshot was taken and what that does to the picture.

Each snapshot is the same orchard at another hour or season: the sun (shadows), the foliage
colour (spring green, autumn yellowing), exposure and white balance, small canopy changes (wind,
growth) and a small misregistration of the camera (rotation, translation, scale).
"""
from dataclasses import dataclass

import numpy as np

# The paper's orchard (Kibbutz Lavi, northern Israel); sets the sun's path.
LATITUDE_DEG = 32.8

# The paper's campaign: plot A through an April day, then November. Snapshot k takes entry k;
# beyond the list, months and hours are drawn from the seed.
SCHEDULE = [(4, 9.5), (4, 12.5), (4, 16.0), (11, 10.5), (11, 13.5), (4, 7.5), (11, 15.0),
            (4, 14.0)]


@dataclass
class SnapshotCondition:
    name: str
    month: int
    hour: float                  # local solar time
    sun_azimuth_deg: float       # from north, clockwise
    sun_elevation_deg: float
    season: str                  # "spring" or "autumn"
    foliage_hsv: tuple           # mean leaf colour, OpenCV units (H 0-180, S and V 0-255)
    exposure: float              # global gain
    white_balance: tuple         # B, G, R gains
    shadow_strength: float       # fraction of light removed in full shadow
    growth: float                # canopy scale relative to the layout
    wind_shift: tuple            # m, crown lean
    rustle_scale: float          # std of harmonic changes, relative to each harmonic's std
    rotation_deg: float          # camera misregistration relative to the first snapshot
    translation: tuple           # m
    scale: float

    def to_dict(self):
        return {
            "month": self.month, "hour": round(self.hour, 3), "season": self.season,
            "sun_azimuth_deg": round(self.sun_azimuth_deg, 3),
            "sun_elevation_deg": round(self.sun_elevation_deg, 3),
            "exposure": round(self.exposure, 4),
            # every crown of this flight leans by this much (world metres); the trunks do not
            "crown_shift_m": [round(float(w), 4) for w in self.wind_shift],
            "misregistration": {"rotation_deg": round(self.rotation_deg, 4),
                                "translation_m": [round(t, 4) for t in self.translation],
                                "scale": round(self.scale, 5)},
        }


def sun_position(month: int, hour: float, latitude_deg: float = LATITUDE_DEG):
    """Solar azimuth (deg from north, clockwise) and elevation (deg), mid-month, solar time."""
    day = (month - 1) * 30.4 + 15
    decl = np.deg2rad(-23.44 * np.cos(2 * np.pi / 365.0 * (day + 10)))
    lat = np.deg2rad(latitude_deg)
    ha = np.deg2rad(15.0 * (hour - 12.0))
    east = -np.cos(decl) * np.sin(ha)
    north = np.sin(decl) * np.cos(lat) - np.cos(decl) * np.sin(lat) * np.cos(ha)
    up = np.sin(decl) * np.sin(lat) + np.cos(decl) * np.cos(lat) * np.cos(ha)
    az = np.rad2deg(np.arctan2(east, north)) % 360.0
    el = np.rad2deg(np.arcsin(np.clip(up, -1, 1)))
    return float(az), float(el)


def make_conditions(count: int, seed: int):
    """Conditions of `count` snapshots; the first one defines the reference camera pose."""
    if count < 1:
        raise ValueError(f"need at least one snapshot (got {count})")
    out = []
    for k in range(count):
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5A4B, k]))
        if k < len(SCHEDULE):
            month, hour = SCHEDULE[k]
        else:
            month, hour = int(rng.choice([4, 11])), float(rng.uniform(8.0, 16.5))
        az, el = sun_position(month, hour)
        el = max(el, 12.0)  # UAV flights happen in daylight; keep shadows of bounded length
        autumn = month >= 9
        if autumn:  # November almonds: yellowing, a little lighter
            foliage = (rng.uniform(28.5, 31.5), rng.uniform(120, 150), rng.uniform(120, 145))
        else:
            foliage = (rng.uniform(37, 43), rng.uniform(120, 155), rng.uniform(95, 125))
        first = k == 0
        out.append(SnapshotCondition(
            name=f"snapshot_{k:02d}", month=month, hour=hour, sun_azimuth_deg=az,
            sun_elevation_deg=el, season="autumn" if autumn else "spring",
            foliage_hsv=foliage,
            exposure=1.0 if first else float(rng.uniform(0.88, 1.12)),
            white_balance=(1.0, 1.0, 1.0) if first else tuple(rng.uniform(0.95, 1.05, 3)),
            shadow_strength=float(rng.uniform(0.45, 0.6)),
            growth=(1.04 if autumn else 1.0) * (1.0 if first else float(rng.uniform(0.985, 1.015))),
            wind_shift=(0.0, 0.0) if first else tuple(rng.normal(0, 0.06, 2)),
            rustle_scale=0.0 if first else 0.18,
            rotation_deg=0.0 if first else float(rng.uniform(-1.5, 1.5)),
            translation=(0.0, 0.0) if first else tuple(rng.uniform(-1.5, 1.5, 2)),
            scale=1.0 if first else float(rng.uniform(0.98, 1.02)),
        ))
    return out
