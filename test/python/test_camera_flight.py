"""A camera that flies (experiments.camera_flight): the profile file, the UAV's frames along a
trajectory, and the world the frames are rendered over."""
import math
import os

import numpy as np
import pytest
import yaml

from canopy_mcl import _core
from canopy_mcl.experiments.camera_flight import FlightProfile, flight_frames, render_frame, top_view_world

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config", "flight_default.yaml")


def test_the_shipped_default_profile_names_every_key_at_its_default():
    with open(CONFIG) as f:
        shipped = yaml.safe_load(f)
    assert FlightProfile.from_dict(shipped) == FlightProfile()
    assert set(shipped) == {f for f in FlightProfile.__dataclass_fields__}


def test_a_profile_refuses_unknown_keys_and_bad_values_by_name(tmp_path):
    with pytest.raises(ValueError, match="unknown keys altitude"):
        FlightProfile.from_dict({"altitude": 30})
    with pytest.raises(ValueError, match="frame_middle"):
        FlightProfile.from_dict({"frame_middle": 1.5})
    with pytest.raises(ValueError, match="turn_with_robot is true or false"):
        FlightProfile.from_dict({"turn_with_robot": "no"})
    with pytest.raises(ValueError, match="above the crowns"):
        FlightProfile.from_dict({"altitude_m": 5})
    bad = tmp_path / "p.yaml"
    bad.write_text("- 1\n")
    with pytest.raises(ValueError, match="p.yaml: a flight profile is a mapping"):
        FlightProfile.load(str(bad))


def u_turn(rate=30.0):
    """East along y = 40 for 30 s at 1 m/s, a turn on the spot, back west."""
    t = np.arange(0, 30, 1 / rate)
    east = np.column_stack([10 + t, np.full_like(t, 40.0), np.zeros_like(t)])
    turn = np.column_stack([np.full(int(3 * rate), 40.0), np.full(int(3 * rate), 40.0),
                            np.linspace(0, math.pi, int(3 * rate))])
    west = np.column_stack([40 - t, np.full_like(t, 40.0), np.full_like(t, math.pi)])
    return np.vstack([east, turn, west])


def test_each_frame_keeps_the_vehicle_in_its_middle_and_the_camera_in_the_profile():
    profile = FlightProfile()
    poses = u_turn()
    frames = flight_frames(poses, 30.0, profile)
    expected = len(range(0, len(poses), 3))
    assert 0.9 * expected < len(frames) < expected  # about 2 % dropped
    camera = profile.camera()
    for f in frames:
        px = _core.image_point(camera, f.pose, (poses[f.step, 0], poses[f.step, 1], 0.0))
        assert px == pytest.approx(f.vehicle_px, abs=1e-6)  # the vehicle's ground point is at its pixel
        assert abs(px[0] - camera.K[0, 2]) <= 0.25 * profile.width_px + 1e-6
        assert abs(px[1] - camera.K[1, 2]) <= 0.25 * profile.height_px + 1e-6
        assert abs(f.pose.position[2] - profile.altitude_m) <= profile.altitude_drift_m
        axis = np.asarray(f.pose.rotation)[:, 2]
        assert math.degrees(math.acos(-axis[2])) <= profile.tilt_max_deg + 1e-9
    # the UAV turned after the robot: its heading at the end is about the robot's
    end = frames[-1]
    drift = math.radians(profile.yaw_drift_deg_per_min) * end.step / 30.0 / 60.0
    assert abs(math.remainder(end.uav_yaw - drift - math.pi, 2 * math.pi)) < 0.1


def test_the_world_raises_each_canopy_to_a_dome():
    profile = FlightProfile()
    mask = np.zeros((200, 200), np.uint8)
    yy, xx = np.mgrid[:200, :200]
    mask[(xx - 100) ** 2 + (yy - 100) ** 2 <= 60 ** 2] = 255
    bgr = np.full((200, 200, 3), 128, np.uint8)
    world = top_view_world(bgr, mask, 0.05, profile)
    height = world.height
    assert height[100, 100] == pytest.approx(profile.crown_height_m, abs=0.01)  # the top at its centre
    assert profile.crown_base_m <= height[100, 40] <= profile.crown_base_m + 0.25 * (profile.crown_height_m - profile.crown_base_m)
    assert height[0, 0] == 0 and height[100, 170] == 0                        # the ground
    assert np.all(np.diff(height[100, 41:101]) >= -1e-6)                     # rising to the top
    camera = _core.PinholeCamera.with_field_of_view(320, 240, math.radians(60))
    # from straight above, the dome's top is where it stands and the view is the texture
    frame = render_frame(_core.ViewRenderer(camera), world,
                         type("F", (), {"pose": _core.nadir_camera(5, 5, 20, 0), "blur": (0, 0), "exposure": 1.0})())
    assert frame.shape == (240, 320, 3)
    assert np.abs(frame[100:140, 140:180].astype(int) - 128).max() <= 1


def test_a_runs_scans_given_as_frames_localize_as_the_scans_cast_on_the_mask():
    """The offline runner's camera path: the same scans given per step as frames give the same
    run, bit for bit, as when the runner casts them on the mask itself; steps without a frame
    leave the filter as no scan message would."""
    from canopy_mcl.localization import simulation
    yy, xx = np.mgrid[:400, :600]
    mask = np.zeros((400, 600), np.uint8)
    for cx in range(60, 600, 120):
        for cy in (80, 200, 320):
            mask[(xx - cx) ** 2 + (yy - cy) ** 2 <= 35 ** 2] = 255
    res = 0.05
    canopy_map = _core.build_canopy_map(mask, res)["image"]
    t = np.arange(0, 8, 1 / 30.0)
    poses = np.column_stack([3.0 + 1.0 * t, np.full_like(t, 7.0), np.zeros_like(t)])
    scans = [np.asarray(_core.virtual_scan(mask, x / res - 0.5, 400 - y / res - 0.5, res, heading=yaw)["ranges"],
                        np.float32) for x, y, yaw in poses]
    cast = simulation.run(canopy_map, mask, res, poses, params={"max_particles": 2000}, seed=3)
    given = simulation.run(canopy_map, None, res, poses, params={"max_particles": 2000}, seed=3, frames=scans)
    assert np.array_equal(cast.estimates, given.estimates, equal_nan=True)
    sparse = [s if k % 3 == 0 else None for k, s in enumerate(scans)]
    third = simulation.run(canopy_map, None, res, poses, params={"max_particles": 2000}, seed=3, frames=sparse)
    assert not third.updated[[k for k in range(len(poses)) if k % 3]].any()  # no frame, no update
    with pytest.raises(ValueError, match="frames"):
        simulation.run(canopy_map, None, res, poses, frames=sparse[:-1])
