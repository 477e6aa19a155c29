"""Orchard layout: where the trees stand and what each canopy looks like.

Everything here is in the *world frame*: metres, x to the east (image right), y to the north
(image up), origin at the bottom-left corner of the first snapshot at map resolution. That is
the frame map_server would give the first snapshot's canopy map, so ground truth in metres can
be compared with localization output directly.
"""
from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np

# Canopy outline harmonics: k = 2 .. HARMONICS. Their amplitudes fall off with k so that the
# outline has a few lobes plus a leafy fringe; every tree draws its own, which is what makes
# canopy shapes unique (the property the whole method relies on).
HARMONICS = 40
OUTLINE_VERTICES = 360


@dataclass
class OrchardSpec:
    """What orchard to build. Defaults follow the paper's plot (reference section 1)."""
    rows: int = 8
    trees_per_row: int = 12
    row_spacing: float = 7.1          # m between tree lines
    tree_spacing: float = 5.9         # m between trees in a line
    headland: float = 12.0            # m of open ground around the block
    row_angle_deg: Optional[float] = None  # row direction from east; None: drawn from the seed
    missing_rate: float = 0.05        # fraction of planting positions without a mature tree
    replant_rate: float = 0.4         # fraction of those holding a young replant
    canopy_radius: float = 2.3        # m, mean radius of a mature canopy
    canopy_radius_std: float = 0.25   # m
    planting_jitter: float = 0.12     # m, std of a trunk around its nominal grid position
    ground_cover: str = "soil"        # "soil" (bare soil between rows) or "grass"

    MAX_TREES = 100_000   # planting positions: each is drawn, kept and rendered

    def validate(self):
        if self.rows < 1 or self.trees_per_row < 1:
            raise ValueError("an orchard needs at least one row of one tree "
                             f"(got rows={self.rows}, trees_per_row={self.trees_per_row})")
        if self.rows * self.trees_per_row > self.MAX_TREES:
            raise ValueError(f"rows x trees_per_row = {self.rows} x {self.trees_per_row} planting positions, over the "
                             f"limit of {self.MAX_TREES}")
        for name in ("row_spacing", "tree_spacing", "canopy_radius"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive (got {getattr(self, name)})")
        if self.headland < 0:
            raise ValueError(f"headland must not be negative (got {self.headland})")
        if not 0.0 <= self.missing_rate < 1.0:
            raise ValueError(f"missing_rate must be in [0, 1) (got {self.missing_rate})")
        if self.ground_cover not in ("soil", "grass"):
            raise ValueError(f"ground_cover must be 'soil' or 'grass' (got {self.ground_cover!r})")


@dataclass
class Tree:
    """One planting position that holds a tree (mature or young replant)."""
    row: int                 # 0-based tree line index
    index: int               # 0-based position along the line
    x: float                 # trunk, world metres
    y: float
    radius: float            # mean canopy radius, m
    height: float            # canopy top above ground, m (for shadows)
    crown_base: float        # lowest foliage above ground, m
    harmonics: np.ndarray    # (HARMONICS - 1,) relative amplitudes for k = 2..HARMONICS
    phases: np.ndarray       # (HARMONICS - 1,) radians
    hue_offset: float        # per-tree colour variation (OpenCV hue units)
    vigour: float            # per-tree brightness factor
    young: bool = False
    # Branch tips and gaps: narrow radial bumps (angle rad, half-width rad, relative height).
    bumps: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    @property
    def label(self) -> str:
        """Row number and tree letter, as the paper names trees (e.g. '3/B')."""
        return tree_label(self.row, self.index)


@dataclass
class Orchard:
    spec: OrchardSpec
    seed: int
    row_angle: float                 # radians, row direction from the world x axis
    extent: tuple                    # (width, height) of the world area, m
    centre: tuple                    # block centre, world m
    trees: List[Tree] = field(default_factory=list)
    missing: List[tuple] = field(default_factory=list)  # (row, index) of empty positions
    weeds: np.ndarray = None         # (N, 3): x, y, radius of small weed patches (soil cover)

    def row_axes(self):
        """Unit vectors along the rows and across them, world frame."""
        c, s = np.cos(self.row_angle), np.sin(self.row_angle)
        return np.array([c, s]), np.array([-s, c])

    def nominal_position(self, row: float, index: float) -> np.ndarray:
        """World position of a (possibly fractional) planting position, without jitter."""
        spec = self.spec
        along, across = self.row_axes()
        u = (index - (spec.trees_per_row - 1) / 2.0) * spec.tree_spacing
        v = (row - (spec.rows - 1) / 2.0) * spec.row_spacing
        return np.asarray(self.centre) + u * along + v * across


def tree_label(row: int, index: int) -> str:
    """Row number (1-based) and tree letter (A, B, ..., Z, AA, ...), e.g. '3/B'."""
    return f"{row + 1}/{_letters(index)}"


def _letters(i: int) -> str:
    s = ""
    i += 1
    while i:
        i, r = divmod(i - 1, 26)
        s = chr(ord("A") + r) + s
    return s


def canopy_outline(tree: Tree, n: int = OUTLINE_VERTICES, growth: float = 1.0,
                   rustle: Optional[np.ndarray] = None, shift=(0.0, 0.0)) -> np.ndarray:
    """Closed canopy outline in world metres, (n, 2).

    growth scales the canopy (season), rustle adds to the harmonic amplitudes (wind, small
    shape changes between snapshots), shift moves the whole crown (wind lean).
    """
    theta = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    k = np.arange(2, HARMONICS + 1)[:, None]
    amps = tree.harmonics if rustle is None else tree.harmonics + rustle
    rel = 1.0 + (amps[:, None] * np.cos(k * theta[None, :] + tree.phases[:, None])).sum(axis=0)
    for angle, width, height in tree.bumps:
        d = np.angle(np.exp(1j * (theta - angle)))  # wrapped angular distance
        rel += height * np.exp(-0.5 * (d / width) ** 2)
    r = tree.radius * growth * np.clip(rel, 0.35, None)
    return np.stack([tree.x + shift[0] + r * np.cos(theta),
                     tree.y + shift[1] + r * np.sin(theta)], axis=1)


def harmonic_sigma() -> np.ndarray:
    """Standard deviation of each relative harmonic amplitude, k = 2..HARMONICS."""
    k = np.arange(2, HARMONICS + 1, dtype=float)
    sigma = 0.10 * k ** -0.85
    sigma[(k >= 3) & (k <= 7)] *= 1.7  # a few big lobes: scaffold branches
    return sigma


def make_orchard(spec: OrchardSpec, seed: int) -> Orchard:
    """Lay out the block deterministically from the seed."""
    spec.validate()
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x0C4A]))
    angle_deg = spec.row_angle_deg if spec.row_angle_deg is not None else rng.uniform(-12, 12)
    angle = np.deg2rad(angle_deg)

    # World extent: the rotated block's bounding box, plus canopies, plus headland.
    half_u = (spec.trees_per_row - 1) / 2.0 * spec.tree_spacing
    half_v = (spec.rows - 1) / 2.0 * spec.row_spacing
    c, s = abs(np.cos(angle)), abs(np.sin(angle))
    half_w = c * half_u + s * half_v
    half_h = s * half_u + c * half_v
    pad = spec.canopy_radius * 1.5 + spec.headland
    width, height = 2 * (half_w + pad), 2 * (half_h + pad)
    orchard = Orchard(spec=spec, seed=seed, row_angle=angle, extent=(width, height),
                      centre=(width / 2.0, height / 2.0))

    # Which positions are empty or replanted: an exact count, drawn on its own stream so that it
    # does not depend on the shape draws.
    positions = spec.rows * spec.trees_per_row
    pick = np.random.default_rng(np.random.SeedSequence([seed, 0x1155]))
    gaps = pick.permutation(positions)[:int(round(spec.missing_rate * positions))]
    replants = set(gaps[:int(round(spec.replant_rate * len(gaps)))].tolist())
    gaps = set(gaps.tolist())

    sigma = harmonic_sigma()
    along, _ = orchard.row_axes()
    for row in range(spec.rows):
        for index in range(spec.trees_per_row):
            p = orchard.nominal_position(row, index) + rng.normal(0, spec.planting_jitter, 2)
            flat = row * spec.trees_per_row + index
            missing, young = flat in gaps, flat in replants
            harm = rng.normal(0.0, 1.0, sigma.size) * sigma
            phases = rng.uniform(0, 2 * np.pi, sigma.size)
            # Pruning and hedging elongate crowns along the row: bias the k=2 term that way.
            harm[0] = abs(harm[0]) + 0.05
            phases[0] = -2.0 * np.arctan2(along[1], along[0])
            radius = float(np.clip(rng.normal(spec.canopy_radius, spec.canopy_radius_std),
                                   0.6 * spec.canopy_radius, 1.35 * spec.canopy_radius))
            height_m = float(rng.normal(4.2, 0.4))
            hue_offset = float(rng.normal(0.0, 1.5))
            vigour = float(rng.normal(1.0, 0.06))
            n_bumps = rng.integers(2, 8)
            bumps = np.column_stack([rng.uniform(0, 2 * np.pi, n_bumps),
                                     rng.uniform(0.05, 0.16, n_bumps),
                                     rng.choice([-1.0, 1.0, 1.0], n_bumps)
                                     * rng.uniform(0.08, 0.28, n_bumps)])
            if missing and not young:
                orchard.missing.append((row, index))
                continue
            if young:
                radius *= rng.uniform(0.22, 0.35)
                height_m *= 0.45
                harm *= 0.6
            orchard.trees.append(Tree(row=row, index=index, x=float(p[0]), y=float(p[1]),
                                      radius=radius, height=height_m,
                                      crown_base=0.28 * height_m, harmonics=harm,
                                      phases=phases, hue_offset=hue_offset, vigour=vigour,
                                      young=young, bumps=bumps))

    # Sparse weeds on bare soil: far below the paper's area threshold, so the extraction's
    # area filter has real outliers to remove.
    n_weeds = int(0.006 * width * height)
    orchard.weeds = np.column_stack([rng.uniform(0, width, n_weeds),
                                     rng.uniform(0, height, n_weeds),
                                     rng.uniform(0.08, 0.45, n_weeds)])
    return orchard
