"""The paper's reference instance: a trunk map (a simulated 2-D LiDAR at trunk height, reference
section 1). Trunks are ellipses at the canopy centroids; trunk scans are cast on the trunk image
with the same scan code as canopy scans, but continuously (the vehicle is never hidden)."""
from dataclasses import dataclass

import cv2
import numpy as np

PLOT_A_RADIUS = (0.129, 0.0073)   # m, mean and std of the trunk radius (circumference / 2 pi)


@dataclass
class TrunkDraw:
    """One trunk's random shape, shared by the map and the tracking trunk images."""
    axes_px: tuple        # (a, b) semi-axes, pixels
    angle_deg: float


def draw_trunks(count, resolution, radius=PLOT_A_RADIUS, seed=1):
    """`count` random trunk shapes: each semi-axis is the mean radius in px plus a uniform integer
    deviation within +-(2 std in px), orientation uniform in [0, 360)."""
    rng = np.random.default_rng(seed)
    mean_px = radius[0] / resolution
    dev = int(np.floor(2 * radius[1] / resolution))
    out = []
    for _ in range(count):
        a, b = (max(1, int(round(mean_px)) + int(rng.integers(-dev, dev + 1))) for _ in range(2))
        out.append(TrunkDraw((a, b), float(rng.uniform(0, 360))))
    return out


def trunk_mask(centroids_px, shape, draws):
    """uint8 mask (255 = trunk) with one filled ellipse per centroid, shaped by `draws`."""
    mask = np.zeros(shape[:2], np.uint8)
    for (u, v), d in zip(np.asarray(centroids_px, float).reshape(-1, 2), draws):
        cv2.ellipse(mask, (int(round(u)), int(round(v))), d.axes_px, d.angle_deg, 0, 360, 255, cv2.FILLED)
    return mask


def trunk_masks(map_centroids_px, tracking_centroids_px, shape, resolution, radius=PLOT_A_RADIUS,
                seed=1, match_m=1.0):
    """Trunk masks of the map and of the (registered) tracking image. A tracking trunk within
    match_m of a map trunk takes that trunk's draw (the same tree); others get their own."""
    map_c = np.asarray(map_centroids_px, float).reshape(-1, 2)
    trk_c = np.asarray(tracking_centroids_px, float).reshape(-1, 2)
    draws = draw_trunks(len(map_c) + len(trk_c), resolution, radius, seed)
    map_draws, spare = draws[:len(map_c)], draws[len(map_c):]
    trk_draws = []
    for k, c in enumerate(trk_c):
        if len(map_c):
            d = np.hypot(*(map_c - c).T)
            j = int(np.argmin(d))
            if d[j] * resolution <= match_m:
                trk_draws.append(map_draws[j])
                continue
        trk_draws.append(spare[k])
    return trunk_mask(map_c, shape, map_draws), trunk_mask(trk_c, shape, trk_draws)
