"""How a UAV flies over the robot and what its camera records.

A flight profile names every setting (config/flight_default.yaml holds the default, each key
documented there). Along a trajectory the UAV keeps the vehicle in the middle of its frame
(anywhere in the frame's central `frame_middle`, lagging behind it), its height drifts, its
heading drifts and turns after the robot's at headlands, and its camera tilts a few degrees: each
frame's camera pose (the world is ENU, the ground z = 0) is solved so that the vehicle's ground
point lies at that frame's chosen pixel. The frames are rendered over a top-view world (the
tracking image, its crowns raised to domes of `crown_height_m` over undersides the camera can
see below) through the profile's pinhole
camera with its distortion, then given the exposure drift and motion blur; `dropped_frames` of
them never arrive.
"""
import dataclasses
import math
from dataclasses import dataclass, fields

import numpy as np

from canopy_mcl import _core

# The low-altitude streams a run can take: each name (run_experiment's --camera, a campaign's
# `camera`) and what it is.
CAMERAS = {
    "ortho": "north-up crops of the tracking image at its scale, the vehicle the centre pixel",
    "perspective": "frames through a pinhole camera on a UAV that follows the robot (--flight)",
}
DEFAULT_CAMERA = "ortho"

# Each wandering (height, tilt, exposure, the vehicle's place) is the sum of three sines whose
# periods are these fractions of `drift_period_s` (incommensurate: no visible repeat), their
# phases drawn from the seed: bounded, smooth, the same on every run of a seed.
_WANDER_PERIODS = (1.0, 0.61, 0.37)


@dataclass(frozen=True)
class FlightProfile:
    altitude_m: float = 25.0               # the camera's mean height above the ground
    altitude_drift_m: float = 2.0          # the height wanders within +- this
    drift_period_s: float = 40.0           # time scale of every wandering (height, tilt, exposure, place)
    yaw_drift_deg_per_min: float = 20.0    # the UAV's heading drifts at this rate...
    turn_with_robot: bool = True           # ... and follows the robot's direction of travel (at headlands)
    turn_time_s: float = 4.0               # ... smoothed over this time
    tilt_max_deg: float = 4.0              # the camera's tilt from the nadir, at most
    width_px: int = 1920
    height_px: int = 1080
    horizontal_fov_deg: float = 80.0
    distortion: tuple = (-0.1, 0.0, 0.0, 0.0, 0.0)  # plumb_bob: k1, k2, p1, p2, k3
    frame_rate_hz: float = 10.0
    lag_s: float = 1.0                     # the UAV follows the robot this far behind
    frame_middle: float = 0.5              # the vehicle stays within this central fraction of the frame
    dropped_frames: float = 0.02           # this share of frames never arrives
    motion_blur_px: float = 1.5            # blur along the image's motion, pixels
    exposure_drift: float = 0.15           # the exposure wanders within +- this fraction
    crown_height_m: float = 4.0            # crowns' tops above the ground (domes over the canopy mask)
    crown_base_m: float = 1.5              # crowns' edges above the ground (their widest part)
    crown_bottom_m: float = 0.5            # crowns' lowest foliage, under their centres (no trunk drawn)
    seed: int = 1

    @classmethod
    def from_dict(cls, values):
        """A profile from a dict (a profile YAML); unknown keys are refused by name."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"flight profile: unknown keys {', '.join(unknown)} (known: {', '.join(sorted(known))})")
        out = {}
        for f in fields(cls):
            if f.name not in values:
                continue
            v = values[f.name]
            if isinstance(f.default, bool):
                if not isinstance(v, bool):
                    raise ValueError(f"flight profile: {f.name} is true or false, got {v!r}")
                out[f.name] = v
            elif f.name == "distortion":
                out[f.name] = tuple(float(x) for x in v)
            else:
                out[f.name] = type(f.default)(v)
        profile = cls(**out)
        profile.check()
        return profile

    @classmethod
    def load(cls, path):
        import yaml
        with open(path) as f:
            values = yaml.safe_load(f) or {}
        if not isinstance(values, dict):
            raise ValueError(f"{path}: a flight profile is a mapping of keys to values")
        try:
            return cls.from_dict(values)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{path}: {e}") from None

    def with_(self, **changes):
        return dataclasses.replace(self, **changes)

    def check(self):
        positive = ("altitude_m", "drift_period_s", "turn_time_s", "horizontal_fov_deg", "frame_rate_hz")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"flight profile: {name} must be > 0, got {getattr(self, name)}")
        if not (self.width_px > 0 and self.height_px > 0):
            raise ValueError(f"flight profile: the frame must have pixels, got {self.width_px} x {self.height_px}")
        if not 0 < self.frame_middle <= 1:
            raise ValueError(f"flight profile: frame_middle must be in (0, 1], got {self.frame_middle}")
        if not 0 <= self.dropped_frames < 1:
            raise ValueError(f"flight profile: dropped_frames must be in [0, 1), got {self.dropped_frames}")
        if not self.altitude_drift_m < self.altitude_m - self.crown_height_m:
            raise ValueError("flight profile: the camera must stay above the crowns "
                             "(altitude_m - altitude_drift_m > crown_height_m)")
        if not 0 <= self.crown_bottom_m <= self.crown_base_m <= self.crown_height_m:
            raise ValueError("flight profile: a crown needs 0 <= crown_bottom_m <= crown_base_m <= crown_height_m, "
                             f"got {self.crown_bottom_m}, {self.crown_base_m}, {self.crown_height_m}")
        if len(self.distortion) != 5:
            raise ValueError(f"flight profile: distortion is plumb_bob's 5 values, got {len(self.distortion)}")

    def camera(self):
        return _core.PinholeCamera.with_field_of_view(self.width_px, self.height_px,
                                                      math.radians(self.horizontal_fov_deg), list(self.distortion))


def _wander(rng, period_s):
    """A smooth function of time bounded by [-1, 1]: three sines of periods about period_s."""
    phases = rng.uniform(0, 2 * math.pi, len(_WANDER_PERIODS))
    periods = [period_s * p for p in _WANDER_PERIODS]
    weights = np.array([1.0, 0.6, 0.35])
    weights = weights / weights.sum()
    return lambda t: sum(w * np.sin(2 * np.pi * np.asarray(t) / p + f) for w, p, f in zip(weights, periods, phases))


@dataclass
class Frame:
    step: int               # the trajectory's step whose stamp the frame carries
    pose: object            # _core.CameraPose
    vehicle_px: tuple       # (u, v): where the vehicle's ground point is in the frame
    exposure: float         # the frame's gain
    blur: tuple             # (dx, dy) pixels: the motion blur's direction and length
    uav_yaw: float          # rad, the UAV's heading (its frame's top, ENU)


def _travel_directions(poses, rate, time_constant):
    """The robot's direction of travel at each step, smoothed over `time_constant` (s): the
    heading a following UAV turns to (it keeps its last one while the robot stands)."""
    v = np.gradient(poses[:, :2], axis=0) * rate
    alpha = 1.0 - math.exp(-1.0 / (rate * time_constant))
    smooth = np.zeros_like(v)
    acc = np.array([math.cos(poses[0, 2]), math.sin(poses[0, 2])])
    for k in range(len(v)):
        speed = float(np.hypot(*v[k]))
        if speed > 1e-3:
            acc = (1 - alpha) * acc + alpha * v[k] / speed
        smooth[k] = acc
    return np.arctan2(smooth[:, 1], smooth[:, 0])


def flight_frames(poses, rate, profile):
    """The frames a UAV flying `profile` records over a robot at `poses` ((N, 3) world x, y, yaw
    at `rate` Hz): a Frame per frame that arrives."""
    profile.check()
    poses = np.asarray(poses, float)
    rng = np.random.default_rng(profile.seed)
    altitude, tilt_x, tilt_y, place_u, place_v, exposure = (_wander(rng, profile.drift_period_s) for _ in range(6))
    camera = profile.camera()
    every = max(1, int(round(rate / profile.frame_rate_hz)))
    travel = _travel_directions(poses, rate, profile.turn_time_s)
    if not profile.turn_with_robot:
        travel[:] = travel[0]
    speed = np.hypot(*(np.gradient(poses[:, :2], axis=0) * rate).T)
    focal = camera.K[0, 0]
    half = 0.5 * profile.frame_middle * np.array([profile.width_px, profile.height_px])
    centre = np.array([camera.K[0, 2], camera.K[1, 2]])
    tilt = math.radians(profile.tilt_max_deg) / math.sqrt(2)
    frames = []
    for k in range(0, len(poses), every):
        t = k / rate
        if rng.random() < profile.dropped_frames:
            continue
        forward = travel[k] + math.radians(profile.yaw_drift_deg_per_min) * t / 60.0
        yaw = forward - math.pi / 2   # the image's x axis: its top looks forward
        h = profile.altitude_m + profile.altitude_drift_m * float(altitude(t))
        # where the vehicle is in the frame: a wandering place, ahead of the centre by the lag
        lead = profile.lag_s * speed[k] * focal / h  # pixels towards the frame's top
        offset = np.array([float(place_u(t)), float(place_v(t)) * 0.8]) * half * 0.8 - np.array([0.0, lead])
        px = centre + np.clip(offset, -half, half)
        pose = _core.nadir_camera(0.0, 0.0, h, yaw, tilt * float(tilt_x(t)), tilt * float(tilt_y(t)))
        ground = _core.ground_point(camera, pose, (float(px[0]), float(px[1])), 0.0)
        rotation = np.asarray(pose.rotation)
        position = [poses[k, 0] - ground[0], poses[k, 1] - ground[1], h]
        blur_len = profile.motion_blur_px
        frames.append(Frame(step=k, pose=_core.CameraPose(rotation, position), vehicle_px=(float(px[0]), float(px[1])),
                            exposure=1.0 + profile.exposure_drift * float(exposure(t)),
                            blur=(0.0, -blur_len), uav_yaw=forward))
    return frames


def top_view_world(bgr, canopy_mask, resolution, profile):
    """The tracking image as a world to render (_core.TopViewWorld, the image's frame: world
    x = column * resolution, y up from its bottom row): each canopy of the mask a crown whose top
    is a dome rising from crown_base_m at its edge to crown_height_m at the point farthest inside
    it, and whose underside falls from crown_base_m at its edge to crown_bottom_m there. The
    ground seen under a crown is the soil around it, shaded."""
    import cv2
    mask = (np.asarray(canopy_mask) > 0).astype(np.uint8)
    dist = cv2.distanceTransform(mask, cv2.DIST_L2, 5)
    count, labels = cv2.connectedComponents(mask, connectivity=8)
    deepest = np.zeros(count, np.float32)
    np.maximum.at(deepest, labels.ravel(), dist.ravel())
    depth = np.where(mask > 0, dist / np.maximum(deepest[labels], 1.0), 0.0)
    dome = np.sqrt(np.clip(1.0 - (1.0 - depth) ** 2, 0.0, 1.0))
    p = profile
    height = np.where(mask > 0, p.crown_base_m + (p.crown_height_m - p.crown_base_m) * dome, 0.0)
    bottom = np.where(mask > 0, p.crown_base_m - (p.crown_base_m - p.crown_bottom_m) * dome, 0.0)
    h = mask.shape[0]
    corner = (0.5 * resolution, (h - 0.5) * resolution)
    return _core.TopViewWorld(np.ascontiguousarray(bgr), height.astype(np.float32), corner, resolution,
                              bottom.astype(np.float32), _ground_under_crowns(bgr, mask, resolution))


_SHADE = 0.55          # the ground under a crown, against the open ground around it
_SOIL_REACH_M = 1.5    # how far around a crown its soil colour is taken from


def _ground_under_crowns(bgr, mask, resolution):
    """The open ground's colour carried under the crowns (a blur of the open ground normalized
    by its own weight), shaded."""
    import cv2
    open_ground = (mask == 0).astype(np.float32)
    sigma = max(1.0, _SOIL_REACH_M / resolution)
    small = 4 if sigma > 8 else 1   # the blur on a quarter-size copy: the same colours, 16x less work
    o = cv2.resize(open_ground, None, fx=1 / small, fy=1 / small, interpolation=cv2.INTER_AREA)
    c = cv2.resize(bgr.astype(np.float32), None, fx=1 / small, fy=1 / small, interpolation=cv2.INTER_AREA)
    weight = cv2.GaussianBlur(o, (0, 0), sigma / small)
    soil = cv2.GaussianBlur(c * o[..., None], (0, 0), sigma / small) / np.maximum(weight, 1e-3)[..., None]
    soil = cv2.resize(soil, (bgr.shape[1], bgr.shape[0]), interpolation=cv2.INTER_LINEAR)
    under = np.where(mask[..., None] > 0, soil * _SHADE, bgr)
    return np.clip(under, 0, 255).astype(np.uint8)


def render_frame(renderer, world, frame, window=None):
    """A frame as the camera records it: the view of the world, with the frame's exposure and
    motion blur (BGR uint8). window (x, y, width, height): only those pixels are made (the rest
    is white), as camera_scan_window gives the part a scan reads."""
    full = renderer.render(world, frame.pose, [255, 255, 255], window)
    if window is None:
        return _recorded(full, frame)
    x, y, w, h = window
    full[y:y + h, x:x + w] = _recorded(full[y:y + h, x:x + w], frame)
    return full


def _recorded(view, frame):
    """The camera's own effects on a rendered view: motion blur, then exposure."""
    import cv2
    dx, dy = frame.blur
    length = int(round(math.hypot(dx, dy)))
    if length >= 2:
        kernel = np.zeros((length, length), np.float32)
        c = (length - 1) / 2
        cv2.line(kernel, (int(round(c - dx / 2)), int(round(c - dy / 2))),
                 (int(round(c + dx / 2)), int(round(c + dy / 2))), 1.0, 1)
        view = cv2.filter2D(view, -1, kernel / max(kernel.sum(), 1.0))
    if frame.exposure != 1.0:
        view = np.clip(view.astype(np.float32) * frame.exposure, 0, 255).astype(np.uint8)
    return view


def relief_planes(canopy_height=None, canopy_relief=None):
    """(canopy_height, canopy_relief) of the camera front end, the core's defaults for None;
    ValueError naming the one that is not metres >= 0."""
    height = _core.DEFAULT_CANOPY_HEIGHT if canopy_height is None else float(canopy_height)
    relief = _core.DEFAULT_CANOPY_RELIEF if canopy_relief is None else float(canopy_relief)
    for name, value in (("canopy_height", height), ("canopy_relief", relief)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{name}: metres >= 0, got {value:g}")
    return height, relief


class FlightCamera:
    """A profile's camera over one tracking image: the world (top_view_world) and the renderer
    made once, for the flights of every trajectory over that image."""

    def __init__(self, tracking_bgr, canopy_mask, resolution, profile):
        self.profile, self.resolution = profile, float(resolution)
        self.camera = profile.camera()
        self.renderer = _core.ViewRenderer(self.camera)
        self.world = top_view_world(tracking_bgr, canopy_mask, resolution, profile)

    def scans(self, poses, rate, canopy_height=None, canopy_relief=None, progress=None):
        """The scans along `poses` ((N, 3) at `rate` Hz): per step the ranges of the frame's scan
        (_core.camera_scan: the VirtualScanNodelet's camera front end), or None where no frame
        arrived; the robot's heading its true yaw (its compass). canopy_height, canopy_relief:
        the front end's planes (defaults the nodelet's)."""
        height, relief = relief_planes(canopy_height, canopy_relief)
        camera = self.camera
        frames = flight_frames(poses, rate, self.profile)
        scans = [None] * len(poses)
        blank = None   # a frame for the vehicle's pixel that sees no ground, made once
        for i, f in enumerate(frames):
            heading = float(poses[f.step, 2])
            window = _core.camera_scan_window(camera, f.pose, f.vehicle_px, height, relief)
            if window is None:   # nothing to scan: the front end says so as it does on a frame
                blank = np.zeros((camera.height, camera.width, 3), np.uint8) if blank is None else blank
                scans[f.step] = _core.camera_scan(blank, camera, f.pose, f.vehicle_px, heading, self.resolution,
                                                  height, relief)
                continue
            # the scan reads a window of the frame: the rest is not rendered (the blur's kernel
            # reaches past the window's edge by a pixel or two, within its margin)
            view = render_frame(self.renderer, self.world, f, _grown(window, camera, 2))
            scans[f.step] = _core.camera_scan(view, camera, f.pose, f.vehicle_px, heading, self.resolution,
                                              height, relief)
            if progress and (i + 1) % max(1, len(frames) // 10) == 0:
                progress(f"  camera: {i + 1}/{len(frames)} frames")
        return scans


def frame_scans(tracking_bgr, canopy_mask, resolution, poses, rate, profile, canopy_height=None, canopy_relief=None,
                progress=None):
    """The scans a camera flying `profile` over the tracking image gives the filter along `poses`
    (FlightCamera.scans, for one trajectory)."""
    return FlightCamera(tracking_bgr, canopy_mask, resolution, profile).scans(poses, rate, canopy_height,
                                                                             canopy_relief, progress)


def _grown(window, camera, px):
    x, y, w, h = window
    x0, y0 = max(0, x - px), max(0, y - px)
    x1, y1 = min(camera.width, x + w + px), min(camera.height, y + h + px)
    return (x0, y0, x1 - x0, y1 - y0)
