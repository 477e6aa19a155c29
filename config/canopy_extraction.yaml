# Canopy extraction (paper Algorithm 1), parameters of canopy_mcl/CanopyMaskNodelet.
# Values: the paper's, as its code ran (reference section 1).

# Metres per pixel of the incoming images. The paper: 0.026 for its 80 m snapshots,
# 0.0157 for the low-altitude video. Required; set it for your camera and altitude.
resolution: 0.026

# "auto" (default): settings derived from the image and its scale (a vegetation index split
# inside the valid area, crowns split into trees by a seeded watershed). "paper": as published.
mode: auto

# Auto mode's soil-hue rule (soil-coloured pixels are not canopy): "auto" decides by the image's
# colourfulness; "on" or "off" whatever the image (e.g. a stream tracked on a map: the map's).
soil_hue: auto

# Green band in OpenCV HSV units (H 0-180, S and V 0-255): H 50-210 deg, S 5-100 %, V 0-100 %.
hsv_lower: [25, 13, 0]
hsv_upper: [105, 255, 255]

# Paper mode: contours with an area at or below this (m^2) are dropped: weeds, noise. 8000 px
# at 0.026 m/px. Given in m^2 so that one value serves every altitude.
min_canopy_area: 5.408
