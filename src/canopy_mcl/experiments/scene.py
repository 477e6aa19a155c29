"""The Scene: what is derived once from an image pair (registration, masks, maps of both
instances, orchard geometry, traversal costs), reused by every trajectory and repetition, saved
and loaded whole (arrays and JSON: nothing that can run code), and the one way trajectories are
planned on it."""
import json
import os
from dataclasses import dataclass, field

import cv2
import numpy as np

from canopy_mcl import _core
from canopy_mcl.frames import pixel_to_world
from canopy_mcl.perception.geometry import OrchardGeometry, find_rows
from canopy_mcl.perception.registration import RegistrationError
from canopy_mcl.perception.two_flights import align, extract_like_map
from canopy_mcl.experiments.trajectories import DEFAULT_RATE, DEFAULT_SPEED, Trajectory, plan
from canopy_mcl.experiments.trunks import PLOT_A_RADIUS, trunk_masks
from canopy_mcl.experiments.vehicles import drive

INSTANCES = ("canopies", "trunks")
SCENE_ARRAYS = "scene.npz"
SCENE_INDEX = "scene.json"   # written last: its presence says the scene is whole


class ExperimentError(ValueError):
    """An experiment cannot run: the message names the input and the problem."""


@dataclass
class Scene:
    resolution: float
    shape: tuple
    geometry: OrchardGeometry        # None when the canopies form no rows (geometry_error says why)
    cost: np.ndarray                 # traversal cost of the map image (for planning)
    maps: dict                       # instance -> map image (paper encoding)
    scan_masks: dict                 # instance -> mask the scans are cast on (tracking, aligned)
    registration: dict = field(default_factory=dict)
    scan_valid: np.ndarray = None    # the aligned tracking image's valid area (rays end at no-data)
    tracking_aligned: np.ndarray = None  # the tracking image (BGR) in the map's pixel frame
    preview: np.ndarray = None       # the map image, at most 1600 px wide (for pictures)
    preview_scale: float = 1.0       # preview px per map px
    localizers: dict = field(default_factory=dict, repr=False)  # simulation.localizer's cache
    canopy_mask: np.ndarray = field(default=None, repr=False)    # the map image's canopy area
    map_valid: np.ndarray = field(default=None, repr=False)      # the map image's valid area
    crown_radius_m: float = 0.0                                  # the map's typical crown radius
    geometry_error: str = ""                                     # why there are no rows

    # Where crowns close an aisle, a robot passes under them (hidden from the UAV, as the
    # paper's vehicle under a canopy) but keeps this far from the trunks.
    TRUNK_CLEARANCE_M = 1.0

    def under_canopy_cost(self):
        """Traversal cost on which the robot may pass under a crown except within
        TRUNK_CLEARANCE_M of its middle (trajectories.plan's fallback)."""
        depth = max(0.6, self.crown_radius_m - self.TRUNK_CLEARANCE_M)
        return _core.traversal_cost(self.canopy_mask, self.resolution, max_depth_m=depth,
                                    canopy_cost=5.0, valid=self.map_valid)

    def trajectory(self, name, vehicle="omni", seed=1, speed=DEFAULT_SPEED, rate=DEFAULT_RATE,
                   waypoints=None) -> Trajectory:
        """The named trajectory (or one through `waypoints`) planned on this scene's map and
        driven by `vehicle` (vehicles.drive: 'omni', the paper's, or 'diff'). Every tool plans
        through here, so a scene gives the same trajectory whichever tool asks."""
        planned = plan(name, self.geometry, self.cost, self.resolution, speed, rate, seed, waypoints,
                       under_canopy=self.under_canopy_cost, no_rows_reason=self.geometry_error)
        return drive(planned, vehicle)

    # Saved: what the scene derives from the images, not the images themselves (tracking_aligned
    # and preview are views of the inputs, there when the scene was prepared from them).
    _ARRAYS = ("cost", "canopy_mask", "map_valid", "scan_valid")
    _FIELDS = ("resolution", "crown_radius_m", "geometry_error", "registration")

    def save(self, folder):
        """Into `folder` (which must exist): SCENE_ARRAYS, then SCENE_INDEX last."""
        arrays = {f"map_{i}": self.maps[i] for i in INSTANCES}
        arrays.update({f"scan_mask_{i}": self.scan_masks[i] for i in INSTANCES})
        arrays.update({k: getattr(self, k) for k in self._ARRAYS if getattr(self, k) is not None})
        np.savez_compressed(os.path.join(folder, SCENE_ARRAYS), **arrays)
        index = {k: getattr(self, k) for k in self._FIELDS}
        index["geometry"] = None if self.geometry is None else self.geometry.to_dict()
        with open(os.path.join(folder, SCENE_INDEX), "w") as f:
            json.dump(index, f)

    @classmethod
    def load(cls, folder) -> "Scene":
        """What save wrote (a scene an earlier version saved has no planning products: cost,
        canopy_mask and map_valid are None). ValueError or OSError names what is missing or not
        what save writes; nothing in the files runs code."""
        with open(os.path.join(folder, SCENE_INDEX)) as f:
            index = json.load(f)
        with np.load(os.path.join(folder, SCENE_ARRAYS), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        if not isinstance(index, dict):
            raise ValueError(f"{folder}/{SCENE_INDEX} is not a scene index")
        try:
            maps = {i: arrays.pop(f"map_{i}") for i in INSTANCES}
            masks = {i: arrays.pop(f"scan_mask_{i}") for i in INSTANCES}
        except KeyError as e:
            raise ValueError(f"{folder}/{SCENE_ARRAYS} has no {e.args[0]}") from None
        resolution = float(index.get("resolution", arrays.pop("resolution", 0.0)))
        geometry = None if index.get("geometry") is None else OrchardGeometry.from_dict(index["geometry"])
        return cls(resolution=resolution, shape=maps["canopies"].shape, geometry=geometry, cost=arrays.get("cost"),
                   maps=maps, scan_masks=masks, registration=index.get("registration", {}),
                   scan_valid=arrays.get("scan_valid"), canopy_mask=arrays.get("canopy_mask"),
                   map_valid=arrays.get("map_valid"), crown_radius_m=float(index.get("crown_radius_m", 0.0)),
                   geometry_error=str(index.get("geometry_error", "")))


def check_extraction(result, what, resolution=None, need_ground=True):
    """Refuses (ExperimentError naming `what`, its valid area and the count) an extraction
    without canopies, or, with need_ground, one whose canopy covers 90 % of the valid area
    (no ground for a robot)."""
    area = f"its valid area of {result.valid_area_m2:.0f} m^2"
    if not result.canopies:
        scale = f" at {resolution:.4g} m/px (is it a top view of an orchard, at this scale?)" if resolution else ""
        raise ExperimentError(f"{what}: no canopies found in {area}{scale}")
    canopy, valid = cv2.countNonZero(result.mask), max(1, cv2.countNonZero(result.valid))
    if need_ground and canopy >= 0.9 * valid:
        raise ExperimentError(f"{what}: canopy over {canopy / valid:.0%} of {area} ({len(result.canopies)} "
                              "trees): no ground for a robot")


def tree_positions(extraction):
    """Where the trees stand, in image pixels: their whole crowns' centroids (position_px). A
    counted crown stops one radius from its seed, so its centroid moves with each flight's light;
    the rows and the trunk reference's trunks are placed at these instead."""
    return np.array([c.position_px for c in extraction.canopies], float).reshape(-1, 2)


def prepare_scene(map_bgr, tracking_bgr, resolution, registration="auto", trunk_radius=PLOT_A_RADIUS,
                  seed=1, map_valid=None, tracking_valid=None, colours="auto") -> Scene:
    """registration: 'auto' (features + RANSAC, canopy_mcl.perception.registration) or 'none' (the
    tracking image is already aligned to the map image, same size). map_valid, tracking_valid:
    the images' valid areas when known (imagery.TopView.valid); the no-data fill in them is found
    in any case. Outside the map's valid area the map is unknown and no path goes; outside the
    tracking image's (aligned) valid area the scans see nothing. colours: the tracking image's
    colours matched to the map image's ('matched'), left ('own'), or matched where that agrees
    better with the map's extraction ('auto'; canopy_mcl.perception.two_flights)."""
    if not resolution > 0:
        raise ExperimentError(f"resolution must be > 0 m/px, got {resolution}")
    h, w = map_bgr.shape[:2]
    try:
        aligned = align(map_bgr, tracking_bgr, tracking_valid, registration)
    except RegistrationError:   # names its inliers and residual
        raise
    except ValueError as e:
        raise ExperimentError(str(e)) from None
    map_ex = _core.extract_canopies(map_bgr, resolution, valid=map_valid)
    # The tracking image is read as the map image was: the map's soil-hue decision (the soil's
    # colour is the orchard's, and another flight's light alone can move an image across the
    # rule's threshold) and, where that agrees better with the map, the map image's colours.
    trk_ex, calibration = extract_like_map(map_ex, map_bgr, aligned, resolution, colours)
    reg_info = dict(aligned.info, calibration=calibration.as_dict())
    map_c = tree_positions(map_ex)
    check_extraction(map_ex, "map image")
    geometry, geometry_error = None, ""
    try:
        geometry = find_rows(pixel_to_world(map_c, resolution, h))
    except ValueError as e:
        # Named trajectories that follow rows are refused later, with this reason; 'coverage'
        # and waypoints in metres still work.
        geometry_error = (f"{len(map_c)} canopies in the map image's valid area of {map_ex.valid_area_m2:.0f} m^2: {e}")
    trunk_map_mask, trunk_trk_mask = trunk_masks(map_c, tree_positions(trk_ex), (h, w), resolution,
                                                 trunk_radius, seed)
    maps = {"canopies": _core.build_canopy_map(map_ex.mask, resolution, valid=map_ex.valid)["image"],
            "trunks": _core.build_canopy_map(trunk_map_mask, resolution, valid=map_ex.valid)["image"]}
    scale = min(1.0, 1600.0 / w)
    preview = cv2.resize(map_bgr, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    return Scene(resolution=resolution, shape=(h, w), geometry=geometry, preview=preview, preview_scale=scale,
                 cost=_core.traversal_cost(map_ex.mask, resolution, valid=map_ex.valid), maps=maps,
                 scan_masks={"canopies": trk_ex.mask, "trunks": trunk_trk_mask},
                 scan_valid=None if trk_ex.valid.all() else trk_ex.valid,
                 registration=reg_info, tracking_aligned=aligned.image, canopy_mask=map_ex.mask,
                 map_valid=map_ex.valid, crown_radius_m=map_ex.crown_radius_m, geometry_error=geometry_error)
