"""Render one top-view image of a synthetic orchard, with its exact canopy mask.

Order of the layers, as light builds a UAV picture: ground (soil or grass, wheel tracks,
headland road, weeds) -> cast shadows -> the ground vehicle (so canopies hide it, as in the
paper) -> canopies (own outline, dome shading, leafy texture) -> camera (exposure, white
balance, vignetting, sensor noise).
"""
import zlib
from dataclasses import dataclass
from typing import Optional

import cv2
import numpy as np

from .conditions import SnapshotCondition
from .layout import Orchard, canopy_outline, harmonic_sigma
from .noise import WorldNoise
from .view import View

SUBPIXEL_BITS = 4  # fillPoly/line fixed-point precision
_SUB = float(1 << SUBPIXEL_BITS)

# Ground colours, BGR 0-255. Terra rossa like the paper's orchard in the Galilee: hue well below
# the paper's HSV band (H >= 25 OpenCV), so bare soil is separable as the paper found.
SOIL_DARK = np.array([68.0, 92.0, 132.0], np.float32)
SOIL_LIGHT = np.array([118.0, 142.0, 172.0], np.float32)
ROAD = np.array([112.0, 136.0, 164.0], np.float32)
# Marker colour of the paper's UGV: H 220 deg, S 80 %, V 85 % (inside the reference's
# vehicle band H 210-230 deg, S and V 60-100 %).
MARKER_BGR = (217.0, 101.0, 43.0)

# Wheel tracks in every aisle: centre offset from the aisle's middle and width, metres.
TRACK_OFFSET, TRACK_WIDTH = 0.8, 0.42
# Herbicide strip along the tree lines in grassed orchards (half width, metres).
STRIP_HALF_WIDTH = 0.9


@dataclass
class Vehicle:
    """The ground vehicle (UGV) with its purple marker (a triangle pointing forward), world pose."""
    x: float
    y: float
    yaw: float = 0.0          # rad, from the world x axis
    length: float = 1.1       # m
    width: float = 0.75       # m
    marker_length: float = 0.6
    marker_width: float = 0.45


@dataclass
class Rendered:
    image: np.ndarray         # (h, w, 3) uint8 BGR
    mask: np.ndarray          # (h, w) uint8, 255 = canopy (ground truth, holes filled)
    vehicle_px: Optional[tuple] = None       # marker centre, pixel coordinates
    vehicle_visible: Optional[float] = None  # fraction of the marker not under a canopy


def _to_fixed(px: np.ndarray) -> np.ndarray:
    return np.round(px * _SUB).astype(np.int32)


def _row_coordinates(orchard: Orchard, view: View):
    """For every pixel: position along the rows and across them, metres from the block centre."""
    p2w = view.pixel_to_world
    along, across = orchard.row_axes()
    c = np.asarray(orchard.centre)
    u = (np.arange(view.width, dtype=np.float32) + 0.5)[None, :]
    v = (np.arange(view.height, dtype=np.float32) + 0.5)[:, None]
    out = []
    for axis in (along, across):
        # coordinate = axis . (p2w @ [u, v, 1] - c), linear in u and v
        a, b, k = axis @ p2w[:, 0], axis @ p2w[:, 1], axis @ (p2w[:, 2] - c)
        out.append(np.float32(a) * u + (np.float32(b) * v + np.float32(k)))
    return out


def _clip01(x: np.ndarray) -> np.ndarray:
    """In-place clip to [0, 1] (much faster than np.clip on large float32 arrays)."""
    np.maximum(x, 0.0, out=x)
    np.minimum(x, 1.0, out=x)
    return x


def _coarse_factor(view: View) -> int:
    """Smooth ground layers are computed on a grid of about 0.1 m and resampled."""
    return max(1, int(round(0.1 / view.resolution)))


def _upsample(coarse: np.ndarray, view: View, f: int) -> np.ndarray:
    """Resample a coarse layer (from _coarse_view(view, f)) onto view's pixels, exactly aligned."""
    m = np.array([[1.0 / f, 0.0, 0.5 / f - 0.5], [0.0, 1.0 / f, 0.5 / f - 0.5]])
    return cv2.warpAffine(coarse, m, (view.width, view.height),
                          flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_REPLICATE)


def _coarse_view(view: View, f: int) -> View:
    return View(int(np.ceil(view.width / f)), int(np.ceil(view.height / f)),
                view.resolution * f, view.world_to_pixel / f)


def _ground_coarse(orchard: Orchard, view: View, noise: WorldNoise):
    """Smooth part of the ground, BGR float32, plus the grass cover (or None)."""
    spec = orchard.spec
    n_large = noise.field("soil_large", 12.0, view)
    n_mid = noise.field("soil_mid", 3.0, view)
    along, across = _row_coordinates(orchard, view)
    mix = _clip01(0.5 + 0.22 * n_large + 0.14 * n_mid)

    half_u = (spec.trees_per_row - 1) / 2.0 * spec.tree_spacing
    half_v = (spec.rows - 1) / 2.0 * spec.row_spacing
    t = across / spec.row_spacing + (spec.rows - 1) / 2.0      # tree lines at integers
    aisle = np.abs(t - np.floor(t) - 0.5) * spec.row_spacing    # m from the aisle's middle
    in_aisles = (t > -1.0) & (t < spec.rows) & (np.abs(along) < half_u + spec.headland * 0.7)
    track = _clip01(1.0 - np.abs(aisle - TRACK_OFFSET) / (TRACK_WIDTH / 2)
                    + 0.35 * noise.field("track_edge", 0.3, view))
    track *= in_aisles

    # Headland road: a 4 m ring around the block, a few metres out.
    du = np.abs(along) - (half_u + 1.6 * spec.canopy_radius + 2.5)
    dv = np.abs(across) - (half_v + 1.6 * spec.canopy_radius + 2.5)
    road = _clip01((2.0 - np.abs(np.maximum(du, dv) - 2.0)) * 1.5 + 0.4 * n_mid)

    ground = SOIL_DARK + mix[..., None] * (SOIL_LIGHT - SOIL_DARK)
    ground += road[..., None] * (ROAD - ground)
    ground *= (1.0 - 0.12 * track)[..., None]  # compacted, darker tracks

    cover = None
    if spec.ground_cover == "grass":
        # Grass in the aisles and headlands; bare along the tree lines, the tracks and the road.
        line_dist = np.abs(t - np.round(t)) * spec.row_spacing
        in_block = (t > -0.5) & (t < spec.rows - 0.5) & (np.abs(along) < half_u + spec.canopy_radius)
        strip = np.where(in_block, _clip01((line_dist - STRIP_HALF_WIDTH) / 0.4), 1.0)
        cover = _clip01(0.85 + 0.5 * noise.field("grass_patch", 2.5, view))
        cover *= strip * (1.0 - track) * (1.0 - road)
        dry = _clip01(0.5 + 0.6 * noise.field("grass_dry", 4.0, view))
        hue = 2.0 * (37.0 - 9.0 * dry + 2.0 * n_mid)       # degrees, 0-360
        sat = _clip01(0.5 + 0.1 * n_mid)
        val = _clip01(0.47 + 0.08 * dry)
        grass = cv2.cvtColor(cv2.merge([hue, sat, val]), cv2.COLOR_HSV2BGR) * 255.0
        ground += cover[..., None] * (grass - ground)
        cover = cover.astype(np.float32)
    return ground.astype(np.float32), cover


def _ground(orchard: Orchard, view: View, noise: WorldNoise) -> np.ndarray:
    """Ground layer, (h, w, 3) float32 BGR."""
    f = _coarse_factor(view)
    coarse, cover = _ground_coarse(orchard, _coarse_view(view, f), noise)
    ground = _upsample(coarse, view, f)
    grain = 1.0 + 0.05 * noise.field("soil_fine", 0.16, view, smooth=False)
    if cover is not None:
        blade = noise.field("grass_blade", 0.06, view, smooth=False)
        grain += 0.13 * blade * _upsample(cover, view, f)
    ground *= grain[..., None]
    if orchard.spec.ground_cover == "soil":
        # Sparse green weeds, far below the extraction's area threshold.
        rng = np.random.default_rng(np.random.SeedSequence([orchard.seed, 0x7EED]))
        ang = np.linspace(0, 2 * np.pi, 14, endpoint=False)
        for x, y, r in orchard.weeds:
            rr = r * rng.uniform(0.6, 1.2, ang.size)
            pts = view.project(np.column_stack([x + rr * np.cos(ang), y + rr * np.sin(ang)]))
            colour = tuple(float(c) for c in np.array([48.0, 98.0, 78.0]) * rng.uniform(0.8, 1.2))
            cv2.fillPoly(ground, [_to_fixed(pts)], colour, cv2.LINE_AA, SUBPIXEL_BITS)
    return ground


def _canopy_polygons(orchard: Orchard, cond: SnapshotCondition, rng):
    sigma = harmonic_sigma()
    polys = []
    for tree in orchard.trees:
        rustle = None
        if cond.rustle_scale > 0:
            rustle = rng.normal(0.0, cond.rustle_scale, sigma.size) * sigma
            rustle[0] = 0.0  # pruning shape does not change between snapshots
        growth = cond.growth * (1.0 + (rng.normal(0, 0.008) if cond.rustle_scale > 0 else 0.0))
        polys.append(canopy_outline(tree, growth=growth, rustle=rustle, shift=cond.wind_shift))
    return polys


def _sun_vector(cond: SnapshotCondition) -> np.ndarray:
    az, el = np.deg2rad(cond.sun_azimuth_deg), np.deg2rad(cond.sun_elevation_deg)
    return np.array([np.cos(el) * np.sin(az), np.cos(el) * np.cos(az), np.sin(el)])


def _shadows(orchard: Orchard, polys, cond: SnapshotCondition, view: View,
             vehicle: Optional[Vehicle]) -> np.ndarray:
    """Cast-shadow coverage in [0, 1]: each crown swept from its base to its top."""
    sun = _sun_vector(cond)
    per_metre = -sun[:2] / sun[2]  # ground displacement of a point per metre of height
    mask = np.zeros((view.height, view.width), np.uint8)
    for tree, poly in zip(orchard.trees, polys):
        centre = poly.mean(axis=0)
        for frac in np.linspace(0.0, 1.0, 6):
            height = tree.crown_base + frac * (tree.height - tree.crown_base)
            # the crown is a dome: lower and upper slices are narrower than the middle
            squeeze = 0.75 + 0.25 * np.sin(np.pi * (0.25 + 0.75 * frac))
            pts = centre + (poly - centre) * squeeze + per_metre * height
            cv2.fillPoly(mask, [_to_fixed(view.project(pts))], 255, cv2.LINE_AA, SUBPIXEL_BITS)
        base = view.project([[tree.x, tree.y]])[0]
        top = view.project([np.array([tree.x, tree.y]) + per_metre * tree.crown_base])[0]
        cv2.line(mask, tuple(_to_fixed(base)), tuple(_to_fixed(top)), 255,
                 max(1, int(round(0.22 / view.resolution))), cv2.LINE_AA, SUBPIXEL_BITS)
    if vehicle is not None:
        pts = _vehicle_body(vehicle, vehicle.length, vehicle.width) + per_metre * 0.7
        cv2.fillPoly(mask, [_to_fixed(view.project(pts))], 255, cv2.LINE_AA, SUBPIXEL_BITS)
    sigma_px = max(0.6, 0.12 / view.resolution)  # penumbra
    return cv2.GaussianBlur(mask, (0, 0), sigma_px).astype(np.float32) * (1.0 / 255.0)


def _vehicle_body(v: Vehicle, length: float, width: float) -> np.ndarray:
    c, s = np.cos(v.yaw), np.sin(v.yaw)
    corners = np.array([[length / 2, width / 2], [-length / 2, width / 2],
                        [-length / 2, -width / 2], [length / 2, -width / 2]])
    return np.array([v.x, v.y]) + corners @ np.array([[c, s], [-s, c]])


def marker_outline(x, y, yaw, length, width) -> np.ndarray:
    """The vehicle's marker, (3, 2) world metres: a triangle pointing along `yaw` (its apex ahead:
    the detector reads the vehicle's heading from it), its centroid at (x, y)."""
    c, s = np.cos(yaw), np.sin(yaw)
    corners = np.array([[2 * length / 3, 0.0], [-length / 3, width / 2], [-length / 3, -width / 2]])
    return np.array([x, y]) + corners @ np.array([[c, s], [-s, c]])


def _marker(v: Vehicle) -> np.ndarray:
    return marker_outline(v.x, v.y, v.yaw, v.marker_length, v.marker_width)


def _draw_vehicle(img: np.ndarray, vehicle: Vehicle, view: View) -> np.ndarray:
    """Draw the UGV on img (in place); return its marker's pixels as a mask."""
    body = _to_fixed(view.project(_vehicle_body(vehicle, vehicle.length, vehicle.width)))
    cv2.fillPoly(img, [body], (70.0, 72.0, 78.0), cv2.LINE_AA, SUBPIXEL_BITS)
    marker = _to_fixed(view.project(_marker(vehicle)))
    cv2.fillPoly(img, [marker], MARKER_BGR, cv2.LINE_AA, SUBPIXEL_BITS)
    marker_mask = np.zeros((view.height, view.width), np.uint8)
    cv2.fillPoly(marker_mask, [marker], 255, cv2.LINE_8, SUBPIXEL_BITS)
    return marker_mask


def _draw_canopies(img: np.ndarray, orchard: Orchard, polys, cond: SnapshotCondition,
                   view: View, noise: WorldNoise) -> np.ndarray:
    """Composite every crown onto img (in place), tree by tree; return the canopy mask.

    Each crown is worked on in its own bounding box: outline coverage with a ragged leafy edge,
    dome shading from the sun, leaf-cluster texture with dark gaps, per-tree colour.
    """
    h, w = view.height, view.width
    mask = np.zeros((h, w), np.uint8)
    sun = _sun_vector(cond)
    p2w = view.pixel_to_world
    blur_px = max(0.7, 0.06 / view.resolution)
    h0, s0, v0 = cond.foliage_hsv
    for tree, poly in zip(orchard.trees, polys):
        px = view.project(poly)
        pad = int(np.ceil(4 * blur_px)) + 3
        u0 = max(int(np.floor(px[:, 0].min())) - pad, 0)
        v0_ = max(int(np.floor(px[:, 1].min())) - pad, 0)
        u1 = min(int(np.ceil(px[:, 0].max())) + pad, w)
        v1 = min(int(np.ceil(px[:, 1].max())) + pad, h)
        if u1 <= u0 or v1 <= v0_:
            continue
        sub = view.cropped(u0, v0_, u1 - u0, v1 - v0_)
        cover = np.zeros((sub.height, sub.width), np.uint8)
        cv2.fillPoly(cover, [_to_fixed(px - (u0, v0_))], 255, cv2.LINE_AA, SUBPIXEL_BITS)
        s = cv2.GaussianBlur(cover, (0, 0), blur_px).astype(np.float32) * (1.0 / 255.0)
        a = _clip01(0.5 + 3.0 * (s - 0.5 + 0.16 * noise.field("crown_edge", 0.07, sub, smooth=False)))

        # Dome normal from the crown centre, in world coordinates.
        uu = np.arange(u0, u1, dtype=np.float32)[None, :] + 0.5
        vv = np.arange(v0_, v1, dtype=np.float32)[:, None] + 0.5
        centre = poly.mean(axis=0)
        radius = tree.radius * cond.growth
        nx = 0.85 / radius * (p2w[0, 0] * uu + p2w[0, 1] * vv + (p2w[0, 2] - centre[0]))
        ny = 0.85 / radius * (p2w[1, 0] * uu + p2w[1, 1] * vv + (p2w[1, 2] - centre[1]))
        nz = np.sqrt(1.0 - np.minimum(nx * nx + ny * ny, 0.9))
        shade = 0.55 + 0.55 * np.maximum(nx * sun[0] + ny * sun[1] + nz * sun[2], 0.0)

        n_leaf = noise.field("leaf", 0.11, sub, smooth=False)
        n_clump = noise.field("clump", 0.45, sub)
        n_gap = noise.field("gap", 0.2, sub, smooth=False)
        n_hue = noise.field("leaf_hue", 0.9, sub)
        hue = 2.0 * (h0 + tree.hue_offset + 1.1 * n_hue + 0.5 * n_leaf)      # degrees
        sat = _clip01((s0 / 255.0) * (1.0 + 0.1 * n_clump))
        gap = 1.0 - 0.45 * _clip01((n_gap - 0.9) * 2.0)
        val = _clip01((v0 / 255.0 * tree.vigour) * shade * (1.0 + 0.2 * n_leaf + 0.1 * n_clump) * gap)
        colour = cv2.cvtColor(cv2.merge([hue, sat, val]), cv2.COLOR_HSV2BGR) * 255.0

        patch = img[v0_:v1, u0:u1]
        patch += a[..., None] * (colour - patch)
        mask[v0_:v1, u0:u1] |= np.where(a >= 0.5, 255, 0).astype(np.uint8)
    return _fill_holes(mask)


def _fill_holes(mask: np.ndarray) -> np.ndarray:
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    out = np.zeros_like(mask)
    cv2.drawContours(out, contours, -1, 255, thickness=cv2.FILLED)
    return out


def render(orchard: Orchard, cond: SnapshotCondition, view: View, noise: WorldNoise,
           vehicle: Optional[Vehicle] = None, camera_effects: bool = True) -> Rendered:
    """Render `view` of `orchard` under `cond`. Deterministic for the same inputs."""
    rng = np.random.default_rng(np.random.SeedSequence(
        [orchard.seed, 0xCA90, zlib.crc32(cond.name.encode())]))
    polys = _canopy_polygons(orchard, cond, rng)
    img = _ground(orchard, view, noise)

    shadow = _shadows(orchard, polys, cond, view, vehicle) * np.float32(cond.shadow_strength)
    # skylight keeps shadows a little blue
    img *= cv2.merge([1.0 - tint * shadow for tint in (0.85, 1.0, 1.05)])

    vehicle_px = visible = marker_mask = None
    if vehicle is not None:
        marker_mask = _draw_vehicle(img, vehicle, view)
        vehicle_px = tuple(float(c) for c in view.project([[vehicle.x, vehicle.y]])[0])

    mask = _draw_canopies(img, orchard, polys, cond, view, noise)
    if marker_mask is not None:
        total = int(np.count_nonzero(marker_mask))
        hidden = int(np.count_nonzero(marker_mask & mask))
        visible = 1.0 - hidden / total if total else 0.0

    if camera_effects:
        yy = ((np.arange(view.height, dtype=np.float32) + 0.5) / view.height - 0.5) * 2
        xx = ((np.arange(view.width, dtype=np.float32) + 0.5) / view.width - 0.5) * 2
        vignette = np.float32(cond.exposure) * (1.0 - 0.07 * (xx[None, :] ** 2 + yy[:, None] ** 2))
        cv2.setRNGSeed(int(rng.integers(0, 2**31 - 1)))
        grain = np.empty((view.height, view.width), np.float32)
        cv2.randn(grain, 0.0, 2.2)
        img = cv2.multiply(img, tuple(float(g) for g in cond.white_balance) + (0.0,))
        img *= vignette[..., None]
        img += grain[..., None]
    out = cv2.convertScaleAbs(img)
    return Rendered(image=out, mask=mask, vehicle_px=vehicle_px, vehicle_visible=visible)
