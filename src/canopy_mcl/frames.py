"""Map frame <-> image pixels, as map_server places an image: origin at the bottom-left corner,
y up, one pixel per `resolution` metres; pixel centres at integer coordinates (x right, y down),
which is what the C++ core's scanner and planner take."""
import numpy as np


def world_to_pixel(xy, resolution, height_px):
    """(..., 2) map metres -> (..., 2) pixel coordinates (floats)."""
    xy = np.asarray(xy, float)
    return np.stack([xy[..., 0] / resolution - 0.5, height_px - xy[..., 1] / resolution - 0.5], axis=-1)


def pixel_to_world(px, resolution, height_px):
    """(..., 2) pixel coordinates -> (..., 2) map metres."""
    px = np.asarray(px, float)
    return np.stack([(px[..., 0] + 0.5) * resolution, (height_px - px[..., 1] - 0.5) * resolution], axis=-1)
