"""The registration baseline (perception.frame_registration): a camera frame registered to the map
image places the vehicle where it is, and a frame that shows nothing of the map is refused."""
import os

import cv2
import numpy as np
import pytest

from canopy_mcl import _core
from canopy_mcl.experiments.camera_flight import FlightProfile, flight_frames, render_frame, top_view_world
from canopy_mcl.perception.frame_registration import FrameRegistrar
from canopy_mcl.perception.registration import RegistrationError


def test_a_frame_of_the_map_places_the_vehicle_and_a_blank_one_is_refused(default_orchard):
    folder, gt = default_orchard
    res = float(gt["resolution"])
    bgr = cv2.imread(os.path.join(folder, gt["snapshots"][0]["image"]))
    mask = _core.extract_canopies(bgr, res).mask
    # flat crowns over the map image itself: what the homography models exactly
    profile = FlightProfile(crown_height_m=0.0, crown_base_m=0.0, crown_bottom_m=0.0, width_px=960, height_px=540, seed=3)
    camera = profile.camera()
    world = top_view_world(bgr, mask, res, profile)
    renderer = _core.ViewRenderer(camera)
    registrar = FrameRegistrar(bgr, res)
    h, w = mask.shape
    errors = []
    for k, (fx, fy) in enumerate([(0.3, 0.4), (0.55, 0.6), (0.7, 0.35)]):
        start = np.array([fx * w * res, fy * h * res])
        poses = np.array([[*(start + [0.1 * i, 0.0]), 0.0] for i in range(40)])
        f = flight_frames(poses, 10.0, profile)[10]
        fix = registrar.locate(render_frame(renderer, world, f), camera.K, camera.D, f.pose.position[2],
                               f.vehicle_px)
        errors.append(np.hypot(fix.x - poses[f.step, 0], fix.y - poses[f.step, 1]))
    assert max(errors) < 0.2, errors
    with pytest.raises(RegistrationError, match="features|matches|homography"):
        registrar.locate(np.full((540, 960, 3), 128, np.uint8), camera.K, camera.D, 25.0, (480, 270))
