"""Camera views: which world area an image shows, at what resolution, with what misregistration."""
from dataclasses import dataclass

import numpy as np


@dataclass
class View:
    """A raster of `width` x `height` pixels; `world_to_pixel` is a 2x3 affine (metres -> px).

    Pixel (u, v) covers [u, u+1) x [v, v+1) with v pointing down, so pixel centres sit at
    half-integer coordinates, as in map_server's convention.
    """
    width: int
    height: int
    resolution: float            # nominal metres per pixel
    world_to_pixel: np.ndarray   # (2, 3)

    @property
    def pixel_to_world(self) -> np.ndarray:
        return invert_affine(self.world_to_pixel)

    def project(self, points_world: np.ndarray) -> np.ndarray:
        p = np.asarray(points_world, dtype=float).reshape(-1, 2)
        return p @ self.world_to_pixel[:, :2].T + self.world_to_pixel[:, 2]

    def cropped(self, u0: int, v0: int, width: int, height: int) -> "View":
        """The sub-window whose top-left pixel is (u0, v0) of this view."""
        a = self.world_to_pixel.copy()
        a[:, 2] -= (u0, v0)
        return View(width, height, self.resolution, a)


def invert_affine(a: np.ndarray) -> np.ndarray:
    m = np.vstack([a, [0.0, 0.0, 1.0]])
    return np.linalg.inv(m)[:2]


def compose_affine(outer: np.ndarray, inner: np.ndarray) -> np.ndarray:
    """outer(inner(p)) for 2x3 affines."""
    m = np.vstack([outer, [0, 0, 1]]) @ np.vstack([inner, [0, 0, 1]])
    return m[:2]


def snapshot_view(extent, resolution: float, rotation_deg: float = 0.0,
                  translation=(0.0, 0.0), scale: float = 1.0) -> View:
    """The full image of the world area `extent` (w, h metres) as a UAV camera saw it.

    Misregistration: the camera's image is the reference image of the world transformed by a
    similarity about the world centre (rotation, translation in metres, scale).
    """
    if resolution <= 0:
        raise ValueError(f"resolution must be positive (got {resolution})")
    w_m, h_m = extent
    width, height = int(np.ceil(w_m / resolution)), int(np.ceil(h_m / resolution))
    base = np.array([[1.0 / resolution, 0.0, 0.0],
                     [0.0, -1.0 / resolution, height]])  # y up -> rows down, origin bottom-left
    th = np.deg2rad(rotation_deg)
    c = np.array([w_m / 2.0, h_m / 2.0])
    rot = scale * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    mis = np.hstack([rot, (c + np.asarray(translation) - rot @ c)[:, None]])
    return View(width, height, resolution, compose_affine(base, mis))
