"""Rows and trees of an orchard found from its canopy centroids, and named points on the lattice.

Trees are assumed closer to each other within a row than across rows (as in the paper's
orchards). Positions are world metres (map frame: x right, y up). A lattice position is
(row, column) in tree units, 1-based as the labels: row 3, column 2 is tree ``3/B``; 3.5 is
the aisle between rows 3 and 4; 2.5 the gap between trees B and C; 0 and R + 1 lie one spacing
outside the block (headlands).
"""
import string
from dataclasses import dataclass

import numpy as np


class GeometryError(ValueError):
    """The centroids do not form an orchard of rows (too few trees, no row structure)."""


def column_label(index):
    """0 -> A, 25 -> Z, 26 -> AA (the paper's tree letters)."""
    letters = ""
    index += 1
    while index:
        index, r = divmod(index - 1, 26)
        letters = string.ascii_uppercase[r] + letters
    return letters


def _half_label(value, label):
    """1-based lattice value -> '3', or '3-4' between 3 and 4."""
    lo = int(np.floor(value + 1e-9))
    if abs(value - lo) < 1e-9:
        return label(lo)
    return f"{label(lo)}-{label(lo + 1)}"


@dataclass
class OrchardGeometry:
    direction: np.ndarray        # unit vector along the rows
    normal: np.ndarray           # unit vector across the rows (direction rotated +90 deg)
    row_offsets: np.ndarray      # per row (sorted), position along `normal`, m
    column_positions: np.ndarray  # per column (sorted), position along `direction`, m
    trees: list                  # dicts: label, row, column (1-based), x, y
    tree_spacing: float
    row_spacing: float

    @property
    def rows(self):
        return len(self.row_offsets)

    @property
    def columns(self):
        return len(self.column_positions)

    @staticmethod
    def _interp(values, spacing, pos):
        """1-based lattice coordinate -> metres, linear between entries, extrapolated by the
        mean spacing beyond them."""
        idx = np.arange(1, len(values) + 1)
        if pos < 1:
            return values[0] - (1 - pos) * spacing
        if pos > len(values):
            return values[-1] + (pos - len(values)) * spacing
        return float(np.interp(pos, idx, values))

    def point(self, row, column):
        """World (x, y) of a lattice position."""
        across = self._interp(self.row_offsets, self.row_spacing, row)
        along = self._interp(self.column_positions, self.tree_spacing, column)
        return along * self.direction + across * self.normal

    def label(self, row, column):
        """'3/B' for a tree, '3-4/B' for the aisle point between 3/B and 4/B, '3/B-C' for the
        gap between 3/B and 3/C; rows 0 and R + 1 and columns 'start' (0) and 'end' (C + 1) are
        headlands, one spacing outside the block."""
        r = _half_label(row, lambda k: str(k))
        c = _half_label(column, lambda k: column_label(k - 1) if 1 <= k <= self.columns
                        else ("start" if k < 1 else "end"))
        return f"{r}/{c}"


def find_rows(centroids, min_trees_per_row=3) -> OrchardGeometry:
    """Rows, columns and tree labels from canopy centroids ((N, 2) world metres)."""
    pts = np.asarray(centroids, float).reshape(-1, 2)
    if len(pts) < 2 * min_trees_per_row:
        raise GeometryError(f"{len(pts)} canopies: too few to find rows "
                            f"(at least {2 * min_trees_per_row} needed)")
    # Row direction and tree spacing from each canopy's nearest neighbour (doubled angles: a
    # vector and its opposite agree).
    d2 = ((pts[:, None, :] - pts[None, :, :]) ** 2).sum(-1)
    np.fill_diagonal(d2, np.inf)
    nn = np.argmin(d2, axis=1)
    vec = pts[nn] - pts
    spacing = float(np.median(np.sqrt(d2[np.arange(len(pts)), nn])))
    ang = 2 * np.arctan2(vec[:, 1], vec[:, 0])
    theta = 0.5 * np.arctan2(np.sin(ang).sum(), np.cos(ang).sum())
    agreement = np.hypot(np.sin(ang).mean(), np.cos(ang).mean())   # 1: all neighbours in line
    if agreement < 0.5:
        raise GeometryError(f"no row direction: the canopies' nearest neighbours agree on one "
                            f"direction only {agreement:.2f} of the way (at least 0.5 in rows)")
    direction = np.array([np.cos(theta), np.sin(theta)])
    normal = np.array([-direction[1], direction[0]])
    # Rows: clusters of the across-row offsets split at gaps wider than half a tree spacing.
    across = pts @ normal
    order = np.argsort(across)
    breaks = np.nonzero(np.diff(across[order]) > 0.5 * spacing)[0] + 1
    groups = [g for g in np.split(order, breaks) if len(g) >= min_trees_per_row]
    if len(groups) < 2:
        raise GeometryError(f"found {len(groups)} row(s) of at least {min_trees_per_row} trees among "
                            f"{len(pts)} canopies: no orchard rows")
    # Refine the direction on all rows at once (total least squares on row-centred points).
    centred = np.vstack([pts[g] - pts[g].mean(0) for g in groups])
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    direction = vt[0] if vt[0] @ direction >= 0 else -vt[0]
    normal = np.array([-direction[1], direction[0]])
    groups.sort(key=lambda g: float(np.median(pts[g] @ normal)))
    row_offsets = np.array([float(np.median(pts[g] @ normal)) for g in groups])
    # Columns: along-row positions on a common lattice (phase from the circular mean).
    along = pts @ direction
    steps = np.concatenate([np.diff(np.sort(along[g])) for g in groups])
    steps = steps[(steps > 0.6 * spacing) & (steps < 1.4 * spacing)]
    if len(steps):
        spacing = float(np.median(steps))
    members = np.concatenate(groups)
    phase_ang = 2 * np.pi * along[members] / spacing
    phase = spacing * np.arctan2(np.sin(phase_ang).mean(), np.cos(phase_ang).mean()) / (2 * np.pi)
    index = np.round((along - phase) / spacing).astype(int)
    first = index[members].min()
    n_cols = index[members].max() - first + 1
    columns = np.array([along[members][index[members] == first + c].mean()
                        if np.any(index[members] == first + c) else phase + (first + c) * spacing
                        for c in range(n_cols)])
    trees = []
    for r, g in enumerate(groups, start=1):
        for k in g[np.argsort(along[g])]:
            c = int(index[k] - first) + 1
            trees.append({"label": f"{r}/{column_label(c - 1)}", "row": r, "column": c,
                          "x": float(pts[k, 0]), "y": float(pts[k, 1])})
    row_spacing = float(np.mean(np.diff(row_offsets)))
    return OrchardGeometry(direction=direction, normal=normal, row_offsets=row_offsets,
                           column_positions=columns, trees=trees, tree_spacing=spacing,
                           row_spacing=row_spacing)
