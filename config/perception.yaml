# Perception parameters: canopy_mcl/VirtualScanNodelet (the low-altitude stream) and, for the
# extraction keys, canopy_map_server (the map image). Defaults: the paper's values
# (reference section 1) where the paper had one.

# Metres per pixel: not set here. The map image's comes from its GeoTIFF georeference or the
# launch's map_resolution; the stream's from stream_resolution, else the map's (an orthophoto
# stream at the map's scale). The paper: 0.026 for its 80 m snapshots, 0.0157 for its 20 m video.

# Canopy extraction. "auto" (default): settings derived from the image and its scale (a
# vegetation index split inside the valid area, crowns split into trees by a seeded watershed;
# docs/parameters.md). "paper": the fixed HSV band and area threshold, as published.
mode: auto
# Auto mode's soil-hue rule: "auto" (by the image's colourfulness), "on" or "off". For the
# stream, give the map's decision (build_canopy_map prints it): another flight's light alone can
# move a frame across the rule's threshold.
soil_hue: auto
hsv_lower: [25, 13, 0]       # OpenCV HSV (H 0-180, S and V 0-255)
hsv_upper: [105, 255, 255]
min_canopy_area: 5.408       # m^2, paper mode (8000 px at 0.026 m/px)
separate_touching: false     # split touching crowns (one canopy per crown)

# Virtual scan (paper Algorithm 2): 360 beams, 3-250 px at 0.026 m/px.
beams: 360
range_min: 0.078             # m
range_max: 6.5               # m
frame_id: base_link          # the robot's frame the scan is published in (REP 105); with a marker,
                             # its x axis is the marker's forward

# The robot's heading in the stream, which turns each scan from the image's axes into frame_id:
# "auto" tries the marker (a marker that points forward; one that shows only its long axis, when
# a heading from the last heading_hold seconds tells front from back), then tf; "marker" or "tf"
# alone; "image_axes": the robot faces the image's x axis (the paper's vehicle, which never
# turns). With no heading the scan is published without ranges (the filter moves the particles
# by the odometry only) and a warning says why.
heading_source: auto
heading_hold: 1.0                    # s
# tf: the robot's heading is frame_id's yaw in robot_compass_frame, the image's is the camera's
# (the Image's frame_id, an optical frame) in camera_compass_frame; both frames ENU (REP 103),
# e.g. odom when the odometry fuses a compass, the UAV's local ENU frame for the camera.
robot_compass_frame: enu
camera_compass_frame: ""             # empty: robot_compass_frame
tf_wait: 0.2                         # s (wall clock) an image waits for the compasses at its stamp

# A camera that flies: "camera: true" takes the stream as a camera's (image + camera_info beside it,
# the camera's pose from tf camera_compass_frame -> the image's frame, that compass frame on the
# ground). Each frame is resampled around the vehicle onto planes above the ground, north-up at the
# stream's scale (stream_resolution, else the map's), onto the plane of the crowns' widest part,
# and scanned there. A beam towards the camera's nadir meets a crown's far side, which the camera
# sees over the crown's top, leaning out: its plane is raised by canopy_relief times the view's
# slope at the vehicle (its distance from the nadir over the camera's height, up to 1).
camera: false
canopy_height: 1.5                   # m: the crowns' widest part (their outline in the map)
canopy_relief: 1.0                   # m: the far sides' plane above canopy_height at a 45-degree view

# Scan origin: "detect" the vehicle's marker in each frame (unless a vehicle_pixel message with
# the frame's stamp arrives), or the image "centre" (simulated streams centred on the vehicle).
origin: detect
vehicle_hsv_lower: [105, 153, 153]   # the paper's purple marker: H 210-230 deg, S, V 60-100 %
vehicle_hsv_upper: [115, 255, 255]
vehicle_pixel_tolerance: 0.05        # s between an image and the vehicle_pixel used for it
