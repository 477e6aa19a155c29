"""A camera frame registered to the map image: the vehicle placed on the map without a filter.

The obvious alternative a user would try before a particle filter, kept as a baseline beside it:
undistort the frame (its CameraInfo), bring it to the map's working scale by its ground sampling
distance at the nadir (height / focal length), match SIFT features against the whole map image
(FLANN, Lowe's ratio test) and fit a homography with RANSAC; the vehicle's pixel through the
homography is its place on the map. SIFT rather than registration.py's ORB: a frame's features
must be found again through a lens, at a scale known only roughly, among the map's repeated
crowns. Every frame on its own: no prior and no history, so a frame either places the vehicle or
fails (too few matches or inliers), and a repeated orchard can place it in the wrong row.
"""
from dataclasses import dataclass

import cv2
import numpy as np

from canopy_mcl.frames import pixel_to_world
from canopy_mcl.perception.registration import RegistrationError

_FLANN_INDEX_KDTREE = 1


@dataclass
class FrameFix:
    x: float            # the vehicle's place, map metres
    y: float
    inliers: int
    matches: int


class FrameRegistrar:
    """Places a frame's vehicle on one map image (its features found once, at `work_resolution`
    m/px)."""

    def __init__(self, map_bgr, resolution, work_resolution=0.05, min_inliers=15, ratio=0.8):
        self.resolution = float(resolution)
        self.scale = min(1.0, self.resolution / work_resolution)   # map pixels -> work pixels
        self.work_resolution = self.resolution / self.scale
        self.height_px = map_bgr.shape[0]
        self.min_inliers, self.ratio = min_inliers, ratio
        self._sift = cv2.SIFT_create()
        small = cv2.resize(map_bgr, None, fx=self.scale, fy=self.scale, interpolation=cv2.INTER_AREA)
        self._kp, des = self._sift.detectAndCompute(cv2.cvtColor(small, cv2.COLOR_BGR2GRAY), None)
        if des is None or len(self._kp) < min_inliers:
            raise RegistrationError("the map image has too few features to register frames to")
        cv2.setRNGSeed(1)   # the index's trees are drawn from OpenCV's RNG: the same fixes every run
        self._matcher = cv2.FlannBasedMatcher(dict(algorithm=_FLANN_INDEX_KDTREE, trees=5), dict(checks=64))
        self._matcher.add([des])
        self._matcher.train()

    def locate(self, frame_bgr, K, D, height_m, vehicle_px) -> FrameFix:
        """The vehicle at pixel `vehicle_px` of a frame taken `height_m` above the ground by a camera
        of intrinsics K and plumb_bob distortion D. Raises RegistrationError when the frame does
        not register."""
        K, D = np.asarray(K, float), np.asarray(D, float)
        flat = cv2.undistort(frame_bgr, K, D)
        vehicle = cv2.undistortPoints(np.array([[vehicle_px]], np.float64), K, D, P=K)[0, 0]
        factor = (height_m / K[0, 0]) / self.work_resolution   # frame pixels -> work pixels
        small = cv2.resize(flat, None, fx=factor, fy=factor, interpolation=cv2.INTER_AREA)
        kp, des = self._sift.detectAndCompute(cv2.cvtColor(small, cv2.COLOR_BGR2GRAY), None)
        if des is None or len(kp) < self.min_inliers:
            raise RegistrationError("too few features in the frame")
        pairs = self._matcher.knnMatch(des, k=2)
        good = [p[0] for p in pairs if len(p) == 2 and p[0].distance < self.ratio * p[1].distance]
        if len(good) < self.min_inliers:
            raise RegistrationError(f"only {len(good)} feature matches with the map (need {self.min_inliers})")
        src = np.float32([kp[m.queryIdx].pt for m in good])
        dst = np.float32([self._kp[m.trainIdx].pt for m in good])
        H, mask = cv2.findHomography(src, dst, cv2.RANSAC, ransacReprojThreshold=3.0, maxIters=5000,
                                     confidence=0.999)
        inliers = 0 if mask is None else int(mask.sum())
        if H is None or inliers < self.min_inliers:
            raise RegistrationError(f"no homography with {self.min_inliers} inliers ({inliers} of {len(good)} matches)")
        # pixel centres at integers: a resize by f takes p to (p + 0.5) * f - 0.5
        p = H @ np.array([(vehicle[0] + 0.5) * factor - 0.5, (vehicle[1] + 0.5) * factor - 0.5, 1.0])
        if not abs(p[2]) > 1e-9:
            raise RegistrationError("the homography sends the vehicle to infinity")
        on_map = (p[:2] / p[2] + 0.5) / self.scale - 0.5
        x, y = pixel_to_world(on_map, self.resolution, self.height_px)
        return FrameFix(float(x), float(y), inliers, len(good))
