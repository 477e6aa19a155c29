# One tree canopy seen from above.
# Coordinates are metres in the frame of the enclosing CanopyArray's header: for the virtual scan
# nodelet, the scan's frame (origin at the vehicle, x along the image's right, y along its up).
geometry_msgs/Point centroid
float64 area                    # m^2
geometry_msgs/Polygon contour   # outline, metres (z = 0)
