# The default flight profile of a camera that flies (record_flight --camera perspective): what a
# UAV at 20-30 m records while it follows the robot. Every key of a profile; a profile file may
# give any of them, the rest keep these values (canopy_mcl.experiments.camera_flight.FlightProfile).
altitude_m: 25.0               # the camera's mean height above the ground
altitude_drift_m: 2.0          # the height wanders within +- this
drift_period_s: 40.0           # time scale of every wandering (height, tilt, exposure, the vehicle's place)
yaw_drift_deg_per_min: 20.0    # the UAV's heading drifts at this rate...
turn_with_robot: true          # ... and follows the robot's direction of travel, turning at headlands...
turn_time_s: 4.0               # ... smoothed over this time
tilt_max_deg: 4.0              # the camera's tilt from the nadir, at most
width_px: 1920                 # the frame
height_px: 1080
horizontal_fov_deg: 80.0
distortion: [-0.1, 0.0, 0.0, 0.0, 0.0]   # plumb_bob: k1, k2, p1, p2, k3
frame_rate_hz: 10.0
lag_s: 1.0                     # the UAV follows the robot this far behind
frame_middle: 0.5              # the vehicle stays within this central fraction of the frame's width and height
dropped_frames: 0.02           # this share of frames never arrives
motion_blur_px: 1.5            # blur along the frame's vertical (the UAV flies with its frame's top forward)
exposure_drift: 0.15           # the exposure wanders within +- this fraction
crown_height_m: 4.0            # crowns' tops above the ground: each canopy of the tracking mask a dome...
crown_base_m: 1.5              # ... from this height at its edge (the crown's widest part)
crown_bottom_m: 0.5            # crowns' undersides fall from their edge to this under their centres
seed: 1                        # the wanderings' and the dropped frames' draws
