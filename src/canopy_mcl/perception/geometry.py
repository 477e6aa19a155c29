"""Rows and trees of an orchard found from its canopy centroids, and named points on the lattice.

The planting is a lattice: two basis vectors, found as the most common short vectors between
neighbouring canopies (any angle, rectangular, square or offset rows; missing trees and a few
strays do not change them). The rows run along the shorter vector (trees are closer within a
row than across rows); on a square grid, where both are as short, along the one whose lines
hold more trees (the block's long side), and if that ties too, the one nearer the image's x
axis. Offset (quincunx) plantings shift every other row by half a tree spacing: the shift of
each row is kept (``row_shift``).

Positions are world metres (map frame: x right, y up). A lattice position is (row, column) in
tree units, 1-based as the labels: row 3, column 2 is tree ``3/B``; 3.5 is the aisle between
rows 3 and 4; 2.5 the gap between trees B and C; 0 and R + 1 lie one spacing outside the block
(headlands).
"""
import string
from dataclasses import dataclass, field

import numpy as np


class GeometryError(ValueError):
    """The centroids do not form an orchard of rows (too few trees, no planting lattice)."""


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
    row_shift: np.ndarray = None  # per row, its trees' offset along the row, in tree spacings
                                  # (0 on a rectangular grid, +-0.5 on every other quincunx row)
    lattice: tuple = field(default=None, repr=False)  # the two basis vectors found, m
    note: str = ""               # how the rows were chosen (square grids), for messages

    def __post_init__(self):
        if self.row_shift is None:
            self.row_shift = np.zeros(len(self.row_offsets))

    def to_dict(self):
        """Plain lists and numbers (JSON): what from_dict reads back."""
        return {"direction": [float(v) for v in self.direction], "normal": [float(v) for v in self.normal],
                "row_offsets": [float(v) for v in self.row_offsets],
                "column_positions": [float(v) for v in self.column_positions],
                "trees": [{"label": str(t["label"]), "row": int(t["row"]), "column": int(t["column"]),
                           "x": float(t["x"]), "y": float(t["y"])} for t in self.trees],
                "tree_spacing": float(self.tree_spacing), "row_spacing": float(self.row_spacing),
                "row_shift": [float(v) for v in self.row_shift],
                "lattice": None if self.lattice is None else [[float(c) for c in v] for v in self.lattice],
                "note": self.note}

    @classmethod
    def from_dict(cls, d):
        """The geometry to_dict wrote; GeometryError names the first field that is not one."""
        def vector(key, size=None):
            v = np.asarray(d.get(key), float) if isinstance(d.get(key), list) else None
            if v is None or v.ndim != 1 or (size is not None and len(v) != size) or not np.all(np.isfinite(v)):
                raise GeometryError(f"geometry field '{key}' is not a list of {size or 'some'} finite numbers")
            return v

        def number(key):
            v = d.get(key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
                raise GeometryError(f"geometry field '{key}' is not a positive number")
            return float(v)

        if not isinstance(d, dict):
            raise GeometryError("geometry is not a mapping")
        rows, columns = vector("row_offsets"), vector("column_positions")
        trees = d.get("trees")
        if not isinstance(trees, list) or not all(isinstance(t, dict) and set(t) == {"label", "row", "column", "x", "y"}
                                                  for t in trees):
            raise GeometryError("geometry field 'trees' is not a list of trees (label, row, column, x, y)")
        lattice = d.get("lattice")
        if lattice is not None:
            lattice = np.asarray(lattice, float)
            if lattice.shape != (2, 2) or not np.all(np.isfinite(lattice)):
                raise GeometryError("geometry field 'lattice' is not two 2-D vectors")
            lattice = (lattice[0], lattice[1])
        shift = vector("row_shift", len(rows))
        return cls(direction=vector("direction", 2), normal=vector("normal", 2), row_offsets=rows,
                   column_positions=columns, trees=[dict(t) for t in trees], tree_spacing=number("tree_spacing"),
                   row_spacing=number("row_spacing"), row_shift=shift, lattice=lattice, note=str(d.get("note", "")))

    @property
    def rows(self):
        return len(self.row_offsets)

    @property
    def columns(self):
        return len(self.column_positions)

    @property
    def offset_rows(self):
        """True for a quincunx planting (rows shifted by about half a spacing)."""
        return bool(np.any(np.abs(self.row_shift) > 0.25))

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

    def shift_at(self, row):
        """The along-row shift (tree spacings) at a lattice row, between rows interpolated."""
        if self.rows == 1:
            return float(self.row_shift[0])
        return float(np.interp(row, np.arange(1, self.rows + 1), self.row_shift))

    def point(self, row, column):
        """World (x, y) of a lattice position."""
        across = self._interp(self.row_offsets, self.row_spacing, row)
        along = self._interp(self.column_positions, self.tree_spacing, column) + self.shift_at(row) * self.tree_spacing
        return along * self.direction + across * self.normal

    def label(self, row, column):
        """'3/B' for a tree, '3-4/B' for the aisle point between 3/B and 4/B, '3/B-C' for the
        gap between 3/B and 3/C; rows 0 and R + 1 and columns 'start' (0) and 'end' (C + 1) are
        headlands, one spacing outside the block."""
        r = _half_label(row, lambda k: str(k))
        c = _half_label(column, lambda k: column_label(k - 1) if 1 <= k <= self.columns
                        else ("start" if k < 1 else "end"))
        return f"{r}/{c}"


def _canonical(v):
    """A vector and its opposite as one: the one pointing into the upper half-plane."""
    v = np.array(v, float).reshape(-1, 2)
    flip = (v[:, 1] < 0) | ((v[:, 1] == 0) & (v[:, 0] < 0))
    v[flip] *= -1
    return v


def _circular_phase(values, period):
    """The phase (in [0, period)) that values cluster at, modulo period."""
    a = 2 * np.pi * np.asarray(values) / period
    return (period * np.arctan2(np.sin(a).mean(), np.cos(a).mean()) / (2 * np.pi)) % period


def lattice_basis(pts, neighbours=6, tolerance=0.15):
    """The planting lattice's two basis vectors (m) and the fraction of canopies that fit it.

    Every canopy's vectors to its nearest neighbours vote; a vector's support is the number of
    votes within `tolerance` of its length. The first basis vector is the best supported (the
    shorter on a tie), the second the best supported of those at least 30 degrees off it,
    reduced against the first (Lagrange-Gauss) so that the pair is the shortest basis. The fit:
    the fraction of canopies with a neighbour at +-b1 and one at +-b2 (within 1.5 tolerances)."""
    from scipy.spatial import cKDTree
    tree = cKDTree(pts)
    k = min(neighbours + 1, len(pts))
    dist, idx = tree.query(pts, k)
    vec = _canonical((pts[idx[:, 1:]] - pts[:, None, :]).reshape(-1, 2))
    length = np.linalg.norm(vec, axis=1)
    ok = (length > 0) & (length < 3.0 * np.median(dist[:, 1]))
    vec, length = vec[ok], length[ok]
    if len(vec) < 4:
        raise GeometryError(f"{len(pts)} canopies: too few neighbours to find a planting lattice")
    votes = cKDTree(vec)
    support = np.array([len(votes.query_ball_point(v, tolerance * l)) for v, l in zip(vec, length)])

    def refine(i):
        near = np.linalg.norm(vec - vec[i], axis=1) < tolerance * length[i]
        return vec[near].mean(axis=0)

    order = np.lexsort((length, -support))
    b1 = refine(order[0])
    sine = np.abs(b1[0] * vec[:, 1] - b1[1] * vec[:, 0]) / (np.linalg.norm(b1) * length)
    others = order[sine[order] > 0.5]
    if not len(others):
        raise GeometryError("the canopies line up in one direction only: no second lattice direction")
    b2 = refine(others[0])
    for _ in range(4):    # Lagrange-Gauss: the shortest basis of the same lattice
        if b2 @ b2 < b1 @ b1:
            b1, b2 = b2, b1
        m = np.round(b2 @ b1 / (b1 @ b1))
        if m == 0:
            break
        b2 = b2 - m * b1
    b1, b2 = _canonical(b1)[0], _canonical(b2)[0]
    fits = []
    for b in (b1, b2):
        near = np.zeros(len(pts), bool)
        for sign in (1, -1):
            d, _ = tree.query(pts + sign * b, 1)
            near |= d < 1.5 * tolerance * np.linalg.norm(b)
        fits.append(near)
    found = fits[0] & fits[1]   # a neighbour where the lattice puts one, along both vectors
    return b1, b2, float(found.mean())


def hedgerow_basis(pts, min_concentration=0.6, min_on_lines=0.75):
    """Where the canopies are pieces of hedges (crowns merged along each row and cut apart at
    irregular places, so no lattice of trees fits): the vector along the rows (its length the
    pieces' median spacing along them) and the one across them (the rows' spacing), or None when
    the canopies do not lie on equally spaced parallel lines.

    The lines are the strongest wave of the centroids' Fourier transform: the wave vector k
    (direction 0-180 degrees in 0.5 degree steps, wavelength 0.8-3 times the median
    nearest-neighbour distance, finer waves being its harmonics) where |mean exp(i k.p)| is
    largest. That concentration must reach `min_concentration` (points on lines: near 1; an
    irregular grove: near 0) and what chance alone reaches with this many canopies (the best of
    the M waves tried over N random points: about sqrt(ln M / N), 0.99 for 11 points, 0.65 for
    25, below 0.6 from 30 on), and `min_on_lines` of the canopies must lie within a quarter
    spacing of the lines."""
    from scipy.spatial import cKDTree
    if len(pts) < 6:
        return None
    nn = float(np.median(cKDTree(pts).query(pts, 2)[0][:, 1]))
    centred = pts - pts.mean(axis=0)
    angles = np.radians(np.arange(0.0, 180.0, 0.5))
    normals = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    wavelengths = nn * np.geomspace(0.8, 3.0, 120)
    projections = centred @ normals.T                               # (N, angles)
    best = (0.0, 0, 0)
    for w in wavelengths:
        phase = (2 * np.pi / w) * projections
        r = np.hypot(np.cos(phase).mean(axis=0), np.sin(phase).mean(axis=0))
        a = int(np.argmax(r))
        if r[a] > best[0]:
            best = (float(r[a]), a, w)
    concentration, a, row_spacing = best
    # a few points lie near some set of lines by chance: of 11 at random, 9 in two bands
    chance = np.sqrt(np.log(len(angles) * len(wavelengths)) / len(pts))
    if concentration < max(min_concentration, chance):
        return None
    n = normals[a]
    u = np.array([-n[1], n[0]])
    offsets = pts @ n
    phase = _circular_phase(offsets, row_spacing)
    row_of = np.round((offsets - phase) / row_spacing).astype(int)
    if np.mean(np.abs(offsets - phase - row_of * row_spacing) < 0.25 * row_spacing) < min_on_lines:
        return None
    t = pts @ u
    steps = np.concatenate([np.diff(np.sort(t[row_of == r])) for r in np.unique(row_of)])
    steps = steps[steps > 0]
    step = float(np.median(steps)) if len(steps) else nn
    return _canonical(step * u)[0], _canonical(row_spacing * n)[0]


def find_rows(centroids, min_trees_per_row=3, min_fit=0.5) -> OrchardGeometry:
    """Rows, columns and tree labels from canopy centroids ((N, 2) world metres)."""
    pts = np.asarray(centroids, float).reshape(-1, 2)
    if len(pts) < 2 * min_trees_per_row:
        raise GeometryError(f"{len(pts)} canopies: too few to find rows "
                            f"(at least {2 * min_trees_per_row} needed)")
    b1, b2, hedges = _planting_basis(pts, min_fit)
    direction, tree_spacing, row_spacing, note = _row_direction(pts, b1, b2, hedges)
    groups, direction, row_spacing = _rows(pts, direction, row_spacing, min_trees_per_row)
    normal = np.array([-direction[1], direction[0]])
    row_offsets = np.array([float(np.median(pts[g] @ normal)) for g in groups])
    if len(row_offsets) > 1:
        row_spacing = float(np.median(np.diff(row_offsets)))
    trees, columns, tree_spacing, shift = _columns(pts, groups, direction, tree_spacing)
    return OrchardGeometry(direction=direction, normal=normal, row_offsets=row_offsets,
                           column_positions=columns, trees=trees, tree_spacing=tree_spacing,
                           row_spacing=row_spacing, row_shift=shift, lattice=(b1, b2), note=note)


def _planting_basis(pts, min_fit):
    """The planting lattice's basis (b1, b2) and, where there is no lattice of trees but the
    pieces of hedges lie on equally spaced lines, the hedgerows' basis (else None)."""
    b1, b2, fit = lattice_basis(pts)
    if fit >= min_fit:
        return b1, b2, None
    hedges = hedgerow_basis(pts)
    if hedges is None:
        raise GeometryError(f"no planting lattice, so no rows: only {fit:.0%} of the {len(pts)} canopies have a neighbour "
                            f"where the best lattice ({np.linalg.norm(b1):.1f} m x {np.linalg.norm(b2):.1f} m) "
                            f"puts one (at least {min_fit:.0%} in a planted orchard), and they do not line up "
                            "in hedgerows either; an irregular grove")
    return hedges[0], hedges[1], hedges


def _row_direction(pts, b1, b2, hedges):
    """(direction, tree spacing, row spacing, a note on a square or triangular grid)."""
    cell = abs(b1[0] * b2[1] - b1[1] * b2[0])

    def lines_of(v):
        # how many lines parallel to v the canopies lie on
        u = v / np.linalg.norm(v)
        return len(np.unique(np.round((pts @ np.array([-u[1], u[0]])) / (cell / np.linalg.norm(v)))))

    # Rows run along the shortest lattice vector; on a square or triangular grid several are as
    # short: along the one whose lines hold more trees (fewer lines), then the one nearer x.
    if hedges is not None:
        candidates = [b1]   # along the hedges, whatever the pieces' spacing
    else:
        candidates = [_canonical(i * b1 + j * b2)[0] for i, j in ((1, 0), (0, 1), (1, 1), (1, -1))]
        candidates = [v for v in candidates if np.linalg.norm(v) <= 1.1 * np.linalg.norm(b1)]
    candidates.sort(key=lambda v: (lines_of(v), -abs(v[0]) / np.linalg.norm(v)))
    along = candidates[0]
    tree_spacing = float(np.linalg.norm(along))
    row_spacing = cell / tree_spacing
    # The direction to a fraction of a degree: where the canopies' offsets across the rows
    # bunch most tightly at one phase (a Hough transform of the lattice's lines).
    base_angle = np.arctan2(along[1], along[0])
    best = (-1.0, base_angle)
    for da in np.radians(np.arange(-4.0, 4.001, 0.05)):
        a = base_angle + da
        phase = 2 * np.pi * (pts @ np.array([-np.sin(a), np.cos(a)])) / row_spacing
        concentration = np.hypot(np.cos(phase).mean(), np.sin(phase).mean())
        if concentration > best[0] + 1e-12:
            best = (concentration, a)
    direction = np.array([np.cos(best[1]), np.sin(best[1])])
    if direction[0] < -1e-9 or (abs(direction[0]) <= 1e-9 and direction[1] < 0):
        direction = -direction    # rows run left to right (columns A, B, ... eastwards)
    note = (f"{'square' if len(candidates) == 2 else 'triangular'} grid ({np.linalg.norm(b1):.2f} m x "
            f"{np.linalg.norm(b2):.2f} m): rows taken along {np.degrees(np.arctan2(direction[1], direction[0])):.0f} "
            "deg, the direction whose lines hold more trees" if len(candidates) > 1 else "")
    return direction, tree_spacing, row_spacing, note


def _rows(pts, direction, row_spacing, min_trees_per_row):
    """(each row's canopies, the direction refined on them, row spacing): rows, then the
    direction refined on them, then rows again; strays off every row left out."""
    for _ in range(2):
        normal = np.array([-direction[1], direction[0]])
        across = pts @ normal
        phase = _circular_phase(across, row_spacing)
        row_of = np.round((across - phase) / row_spacing).astype(int)
        residual = np.abs(across - phase - row_of * row_spacing)
        on_row = residual < 0.3 * row_spacing
        rows_found = [r for r in np.unique(row_of[on_row]) if np.sum(on_row & (row_of == r)) >= min_trees_per_row]
        if len(rows_found) < 2:
            raise GeometryError(f"found {len(rows_found)} row(s) of at least {min_trees_per_row} trees among "
                                f"{len(pts)} canopies: no orchard rows")
        groups = [np.nonzero(on_row & (row_of == r))[0] for r in rows_found]
        centred = np.vstack([pts[g] - pts[g].mean(0) for g in groups])
        _, _, vt = np.linalg.svd(centred, full_matrices=False)
        direction = vt[0] if vt[0] @ direction >= 0 else -vt[0]
    return groups, direction, row_spacing


def _row_shifts(t, groups, tree_spacing):
    """(each row's shift in tree spacings, the block's column phase): one phase for a
    rectangular grid, or each row in phase with the block or half a spacing off it (quincunx)."""
    members = np.concatenate(groups)
    row_phase = np.array([_circular_phase(t[g], tree_spacing) for g in groups])
    base = row_phase[int(np.argmax([len(g) for g in groups]))]        # the longest row's phase
    shift = ((row_phase - base) / tree_spacing + 0.5) % 1.0 - 0.5      # in [-0.5, 0.5)
    offset = np.abs(shift) > 0.25
    if offset.mean() < 0.25:   # short rows' phases are noisy: one phase for all
        return np.zeros(len(groups)), _circular_phase(t[members], tree_spacing)
    aligned = np.concatenate([g for g, o in zip(groups, offset) if not o])
    return np.where(offset, 0.5, 0.0), _circular_phase(t[aligned], tree_spacing)


def _columns(pts, groups, direction, tree_spacing):
    """(trees with their labels, column positions, tree spacing, each row's shift)."""
    t = pts @ direction
    steps = np.concatenate([np.diff(np.sort(t[g])) for g in groups])
    steps = steps[(steps > 0.6 * tree_spacing) & (steps < 1.4 * tree_spacing)]
    if len(steps):
        tree_spacing = float(np.median(steps))
    members = np.concatenate(groups)
    shift, base = _row_shifts(t, groups, tree_spacing)
    shift_of = np.zeros(len(pts))
    for r, g in enumerate(groups):
        shift_of[g] = shift[r]
    index = np.round((t - base - shift_of * tree_spacing) / tree_spacing).astype(int)
    first, last = index[members].min(), index[members].max()
    unshifted = t - shift_of * tree_spacing
    columns = np.array([unshifted[members][index[members] == c].mean()
                        if np.any(index[members] == c) else base + c * tree_spacing
                        for c in range(first, last + 1)])
    trees = []
    for r, g in enumerate(groups, start=1):
        for k in g[np.argsort(t[g])]:
            c = int(index[k] - first) + 1
            trees.append({"label": f"{r}/{column_label(c - 1)}", "row": r, "column": c,
                          "x": float(pts[k, 0]), "y": float(pts[k, 1])})
    return trees, columns, tree_spacing, shift
