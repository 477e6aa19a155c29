"""World-fixed noise fields.

Texture (soil grain, leaf clusters, ragged crown edges) belongs to the world, not to the picture:
the same leaves are seen in every snapshot, from whatever camera pose and at whatever resolution.
Each field is a grid of seeded Gaussian values at a given cell size in metres, resampled into a
view with one affine warp (cheap, and multi-threaded inside OpenCV).
"""
import zlib

import cv2
import numpy as np

from .view import View, compose_affine

MARGIN_M = 25.0  # fields extend this far beyond the world area (misregistered views, windows)


class WorldNoise:
    def __init__(self, seed: int, extent):
        self.seed = seed
        self.extent = extent
        self._grids = {}

    def _grid(self, name: str, cell: float) -> np.ndarray:
        key = (name, cell)
        if key not in self._grids:
            rng = np.random.default_rng(np.random.SeedSequence([self.seed, zlib.crc32(name.encode())]))
            nx = int(np.ceil((self.extent[0] + 2 * MARGIN_M) / cell)) + 4
            ny = int(np.ceil((self.extent[1] + 2 * MARGIN_M) / cell)) + 4
            self._grids[key] = rng.standard_normal((ny, nx), dtype=np.float32)
        return self._grids[key]

    def field(self, name: str, cell: float, view: View, smooth: bool = True) -> np.ndarray:
        """Noise of roughly unit standard deviation with features of size `cell` metres.

        smooth=True uses bicubic interpolation (for cells several pixels wide); False uses
        bilinear (cheaper; fine when cells are only a few pixels).
        """
        grid = self._grid(name, cell)
        # dst pixel -> world -> grid index (grid cell centres at integers)
        world_to_grid = np.array([[1.0 / cell, 0.0, MARGIN_M / cell],
                                  [0.0, 1.0 / cell, MARGIN_M / cell]])
        m = compose_affine(world_to_grid, view.pixel_to_world)
        m[:, 2] += 0.5 * m[:, 0] + 0.5 * m[:, 1]  # sample at pixel centres
        out = cv2.warpAffine(grid, m, (view.width, view.height),
                             flags=(cv2.INTER_CUBIC if smooth else cv2.INTER_LINEAR)
                             | cv2.WARP_INVERSE_MAP,
                             borderMode=cv2.BORDER_REFLECT)
        # interpolating white noise lowers its std; these factors bring it back to about 1
        out *= 1.165 if smooth else 1.5
        return out
