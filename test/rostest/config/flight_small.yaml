# The default flight profile (config/flight_default.yaml) with small, slow frames: a rostest's bag
# stays a few hundred MB and renders in a minute.
width_px: 640
height_px: 360
frame_rate_hz: 5.0
