"""The paper's virtual trajectories (Figure 3) for any orchard: named lattice waypoints, segments
planned with 8-connected A* on the map's traversal cost (the C++ core), one pose per 1/rate s.

The vehicle never turns (heading 0), as in the original experiments; odometry is the increment
between consecutive poses.
"""
import csv
import json
import math
import os
import re
from dataclasses import dataclass, field

import cv2
import numpy as np

from canopy_mcl import _core
from canopy_mcl.frames import pixel_to_world, world_to_pixel
from canopy_mcl.perception.geometry import OrchardGeometry, column_label

# The paper's five need the orchard's rows; "coverage" works on any map.
ROW_TRAJECTORIES = ("narrow_passage", "wide_passage", "s_patrol", "fork_patrol", "series_of_tasks")
TRAJECTORIES = ROW_TRAJECTORIES + ("coverage",)
COVERAGE_SPACING_M = 13.0   # between sweep lines: twice the virtual scan's 6.5 m range
DETOUR_FACTOR, DETOUR_SLACK_M = 1.5, 2.0   # see plan(): when a segment passes under crowns instead
DEFAULT_SPEED = 1.0   # m/s (the original: 1 px or 1.41 px per 30 Hz frame, 0.8-1.1 m/s)
DEFAULT_RATE = 30.0   # Hz, the low-altitude video's frame rate


class TrajectoryError(ValueError):
    """A trajectory cannot be built or read: the message names the waypoint, file or row."""


@dataclass
class Trajectory:
    name: str
    poses: np.ndarray                 # (N, 3) x, y, yaw (world metres, rad)
    rate: float = DEFAULT_RATE
    waypoints: list = field(default_factory=list)  # (label, x, y)

    @property
    def times(self):
        return np.arange(len(self.poses)) / self.rate

    @property
    def duration(self):
        return (len(self.poses) - 1) / self.rate

    @property
    def length(self):
        return float(np.sum(np.hypot(*np.diff(self.poses[:, :2], axis=0).T)))

    def write_csv(self, path):
        """t, x, y, yaw per step (header row), written atomically."""
        tmp = f"{path}.part"
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t", "x", "y", "yaw"])
            for t, (x, y, yaw) in zip(self.times, self.poses):
                w.writerow([f"{t:.6f}", f"{x:.4f}", f"{y:.4f}", f"{yaw:.6f}"])
        os.replace(tmp, path)


def save_trajectories(path, trajectories):
    """{name: Trajectory} into one .npz (each one's poses, and a JSON index of names, rates and
    waypoints): plain arrays, read back by load_trajectories without running any code."""
    index = {name: {"rate": float(t.rate), "waypoints": [[str(w[0]), float(w[1]), float(w[2])] for w in t.waypoints]}
             for name, t in trajectories.items()}
    arrays = {f"poses_{k}": np.asarray(t.poses, float) for k, t in enumerate(trajectories.values())}
    with open(path, "wb") as f:
        np.savez_compressed(f, index=np.array(json.dumps(index)), **arrays)


def load_trajectories(path):
    """What save_trajectories wrote: {name: Trajectory}. TrajectoryError names the file and what
    in it is not a trajectory."""
    try:
        with np.load(path, allow_pickle=False) as z:
            index = json.loads(str(z["index"]))
            arrays = {k: z[k] for k in z.files if k != "index"}
    except (OSError, ValueError, KeyError) as e:
        raise TrajectoryError(f"{path}: not a trajectories file ({e})") from None
    if not isinstance(index, dict) or len(arrays) != len(index):
        raise TrajectoryError(f"{path}: its index names {len(index) if isinstance(index, dict) else 'no'} "
                              f"trajectories, it holds {len(arrays)}")
    out = {}
    for k, (name, meta) in enumerate(index.items()):
        poses = arrays.get(f"poses_{k}")
        if poses is None or poses.ndim != 2 or poses.shape[1] != 3 or len(poses) < 1 or not np.all(np.isfinite(poses)):
            raise TrajectoryError(f"{path}: trajectory '{name}' has no (N, 3) finite poses")
        rate = meta.get("rate") if isinstance(meta, dict) else None
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not rate > 0:
            raise TrajectoryError(f"{path}: trajectory '{name}' has no positive rate")
        waypoints = meta.get("waypoints", [])
        if not isinstance(waypoints, list) or not all(isinstance(w, list) and len(w) == 3 for w in waypoints):
            raise TrajectoryError(f"{path}: trajectory '{name}' has waypoints that are not (label, x, y)")
        out[name] = Trajectory(name=str(name), poses=poses.astype(float), rate=float(rate),
                               waypoints=[(str(w[0]), float(w[1]), float(w[2])) for w in waypoints])
    return out


def read_csv(path, name=None) -> Trajectory:
    """A trajectory CSV (t, x, y, yaw; header row; constant time step). TrajectoryError names
    the file and line of the first bad row."""
    if not os.path.isfile(path):
        raise TrajectoryError(f"{path}: no such trajectory file")
    rows = []
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None or [h.strip() for h in header] != ["t", "x", "y", "yaw"]:
            raise TrajectoryError(f"{path}:1: expected the header 't,x,y,yaw', got {header}")
        for line, row in enumerate(reader, start=2):
            if not row:
                continue
            try:
                values = [float(v) for v in row]
            except ValueError:
                raise TrajectoryError(f"{path}:{line}: not a number in {row}") from None
            if len(values) != 4 or not all(math.isfinite(v) for v in values):
                raise TrajectoryError(f"{path}:{line}: expected 4 finite numbers t,x,y,yaw, got {row}")
            if rows and values[0] <= rows[-1][0]:
                raise TrajectoryError(f"{path}:{line}: time {values[0]} does not increase "
                                      f"(previous {rows[-1][0]})")
            rows.append(values)
    if len(rows) < 2:
        raise TrajectoryError(f"{path}: fewer than 2 poses")
    a = np.array(rows)
    dt = np.diff(a[:, 0])
    if np.ptp(dt) > 1e-3 * dt.mean():
        raise TrajectoryError(f"{path}: the time step varies ({dt.min():.4f}-{dt.max():.4f} s); "
                              "one pose per frame at a constant rate is expected")
    return Trajectory(name=name or os.path.splitext(os.path.basename(path))[0], poses=a[:, 1:],
                      rate=1.0 / dt.mean())


def parse_metres(label):
    """'12.5:30' -> (12.5, 30.0), map metres (x right, y up from the image's bottom-left); None
    when the label is not of that form."""
    m = re.fullmatch(r"\s*(-?[0-9.]+(?:[eE][-+]?\d+)?)\s*:\s*(-?[0-9.]+(?:[eE][-+]?\d+)?)\s*", label)
    if not m:
        return None
    try:
        x, y = float(m.group(1)), float(m.group(2))
    except ValueError:
        return None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise TrajectoryError(f"waypoint '{label}': coordinates must be finite metres")
    return x, y


def parse_label(label, geometry: OrchardGeometry):
    """'3-4/B' -> (3.5, 2.0); rows 0..R+1, columns letters, 'start', 'end', or 'B-C'."""
    if geometry is None:
        raise TrajectoryError(f"waypoint '{label}': tree labels need the orchard's rows, and this map has none; "
                              "give waypoints in map metres instead, X:Y (e.g. 12.5:30)")
    m = re.fullmatch(r"\s*(\d+)(?:-(\d+))?\s*/\s*([A-Za-z]+)(?:-([A-Za-z]+))?\s*", label)
    if not m:
        raise TrajectoryError(f"waypoint '{label}': expected ROW[-ROW]/COLUMN[-COLUMN], e.g. 3-4/B, or map "
                              "metres X:Y, e.g. 12.5:30")

    def col(s):
        s = s.upper()
        if s == "START":
            return 0
        if s == "END":
            return geometry.columns + 1
        v = 0
        for ch in s:
            v = v * 26 + ord(ch) - 64
        return v

    r0 = int(m.group(1))
    r1 = int(m.group(2)) if m.group(2) else r0
    c0 = col(m.group(3))
    c1 = col(m.group(4)) if m.group(4) else c0
    if abs(r1 - r0) > 1 or abs(c1 - c0) > 1:
        raise TrajectoryError(f"waypoint '{label}': 'A-B' names neighbours only")
    row, column = (r0 + r1) / 2, (c0 + c1) / 2
    if not (0 <= row <= geometry.rows + 1 and 0 <= column <= geometry.columns + 1):
        raise TrajectoryError(f"waypoint '{label}' is outside the orchard ({geometry.rows} rows, "
                              f"columns A-{column_label(geometry.columns - 1)}, plus headlands)")
    return row, column


def lattice_waypoints(name, geometry: OrchardGeometry, seed=1):
    """The lattice positions (row, column) of a named trajectory (see the README for pictures)."""
    R, C = geometry.rows, geometry.columns
    aisle = R // 2 + 0.5                 # the middle aisle
    along = list(range(0, C + 2))        # headland, every column, headland
    if name == "wide_passage":           # along the middle aisle, headland to headland
        return [(aisle, c) for c in along]
    if name == "narrow_passage":         # across the rows through the gaps of the middle columns
        gap = C // 2 + 0.5
        return [(r / 2, gap) for r in range(0, 2 * R + 3)]
    aisles = [a for a in (aisle - 1, aisle, aisle + 1) if 1 < a < R]
    if name == "s_patrol":               # three aisles, alternately up and down
        out = []
        for k, a in enumerate(aisles):
            out += [(a, c) for c in (along if k % 2 == 0 else along[::-1])]
        return out
    if name == "fork_patrol":            # from the headland into three aisles to mid-row and back
        out = []
        for a in aisles:
            tine = [(a, c) for c in range(0, C // 2 + 2)]
            out += tine + tine[-2::-1]
        return out
    if name == "series_of_tasks":        # six task points in the aisles, seeded, and back
        rng = np.random.default_rng(seed)
        tasks = [(float(rng.integers(1, R)) + 0.5, float(rng.integers(1, C + 1))) for _ in range(6)]
        return [(aisle, 0)] + tasks + [(aisle, 0)]
    raise TrajectoryError(f"unknown trajectory '{name}' (known: {', '.join(TRAJECTORIES)})")


def _smooth(xy, window):
    """Moving average over `window` points; the ends stay where they are."""
    if window < 2 or len(xy) <= window:
        return xy
    kernel = np.ones(window) / window
    pad = window // 2
    padded = np.vstack([np.repeat(xy[:1], pad, 0), xy, np.repeat(xy[-1:], window - 1 - pad, 0)])
    out = np.column_stack([np.convolve(padded[:, i], kernel, mode="valid") for i in range(2)])
    out[0], out[-1] = xy[0], xy[-1]
    return out


def _length(pixels):
    return float(np.sum(np.hypot(*np.diff(np.asarray(pixels, float), axis=0).T)))


def _waypoint_pixel(xy, label, passable, resolution, snap_m):
    """The pixel of a world waypoint, moved to the nearest passable one within snap_m."""
    h, w = passable.shape
    u, v = np.round(world_to_pixel(xy, resolution, h)).astype(int)
    if not (0 <= u < w and 0 <= v < h):
        raise TrajectoryError(f"waypoint {label} lies outside the image (pixel {u}, {v})")
    if passable[v, u]:
        return int(u), int(v)
    r = max(1, int(round(snap_m / resolution)))
    y0, x0 = max(v - r, 0), max(u - r, 0)
    ys, xs = np.nonzero(passable[y0:v + r + 1, x0:u + r + 1])
    near = (xs + x0 - u) ** 2 + (ys + y0 - v) ** 2 <= r * r   # within snap_m, not the box's corners
    xs, ys = xs[near], ys[near]
    if not len(xs):
        raise TrajectoryError(f"waypoint {label} is inside a canopy or off the valid area, with no passable "
                              f"ground within {snap_m} m")
    k = np.argmin((xs + x0 - u) ** 2 + (ys + y0 - v) ** 2)
    return int(xs[k] + x0), int(ys[k] + y0)


def _in_one_open_area(pixels, named, passable, under_canopy, skipped):
    """A named trajectory's waypoints that the robot can reach from one another: those in the
    open area (8-connected passable ground) that holds most of them. A point in a pocket that
    canopies or the parcel's edge close off (a start at the image's border behind merged
    crowns) would otherwise leave every segment from it unplannable. With under_canopy, the
    areas are those of the cost on which the robot may pass under crowns. Returns the kept
    pixels and names, and the under-canopy cost if it was computed (for plan() to reuse)."""
    def areas(open_ground):
        labels = cv2.connectedComponents(open_ground.astype(np.uint8), connectivity=8)[1]   # the A*'s moves
        return [int(labels[v, u]) or -1 - k for k, (u, v) in enumerate(pixels)]   # 0: on no open ground

    relaxed = None
    at = areas(passable)
    if len(set(at)) > 1 and under_canopy is not None:
        relaxed = under_canopy()
        at = areas(passable | np.isfinite(relaxed))
    if len(set(at)) == 1:
        return pixels, named, relaxed
    counts = {a: at.count(a) for a in at}
    main = next(a for a in at if counts[a] == max(counts.values()))   # of the largest, the earliest point's
    for label, a in zip(named, at):
        if a != main:
            skipped.insert(0, f"waypoint {label} cannot be reached from the others: canopies or the valid "
                              "area's edge close it off")
    keep = [k for k, a in enumerate(at) if a == main]
    return [pixels[k] for k in keep], [named[k] for k in keep], relaxed


def coverage_waypoints(cost, resolution, direction=None, spacing_m=COVERAGE_SPACING_M, snap_m=3.0):
    """A lawnmower sweep of the map's open ground: lines spacing_m apart along `direction` (the
    rows', or else the open ground's long axis), on each a point every spacing_m / 2 that has
    open ground (finite cost, as clear of canopies as it gets) within snap_m, the lines swept
    alternately one way and the other (plan() joins the points on the traversal cost). Returns
    [(label, (x, y))] in world metres."""
    h, w = cost.shape
    passable = np.isfinite(cost)
    ys, xs = np.nonzero(passable[::4, ::4])
    if len(xs) < 10:
        raise TrajectoryError("coverage: the map has no open ground")
    pts = pixel_to_world(np.column_stack([xs * 4, ys * 4]), resolution, h)
    if direction is None:
        _, _, vt = np.linalg.svd(pts - pts.mean(axis=0), full_matrices=False)
        direction = vt[0]
    u = np.asarray(direction, float) / np.linalg.norm(direction)
    if u[0] < 0 or (u[0] == 0 and u[1] < 0):
        u = -u
    n = np.array([-u[1], u[0]])
    across, along = pts @ n, pts @ u
    r = max(1, int(round(snap_m / resolution)))
    out = []
    lines = np.arange(across.min() + spacing_m / 2, across.max() + 1e-9, spacing_m)
    for k, c in enumerate(lines):
        ts = np.arange(along.min() + spacing_m / 4, along.max() + 1e-9, spacing_m / 2)
        if k % 2:
            ts = ts[::-1]
        for j, t in enumerate(ts):
            xy = c * n + t * u
            x, y = np.round(world_to_pixel(xy, resolution, h)).astype(int)
            y0, y1, x0, x1 = max(y - r, 0), min(y + r + 1, h), max(x - r, 0), min(x + r + 1, w)
            if y0 >= y1 or x0 >= x1:
                continue
            window = cost[y0:y1, x0:x1]
            vy, vx = np.nonzero(np.isfinite(window))
            if not len(vx):
                continue
            d2 = (vx + x0 - x) ** 2 + (vy + y0 - y) ** 2
            near = d2 <= r * r
            if not near.any():
                continue
            # the most open ground near the point, then the nearest
            pick = np.lexsort((d2[near], window[vy[near], vx[near]]))[0]
            px = np.array([[vx[near][pick] + x0, vy[near][pick] + y0]])
            out.append((f"sweep {k + 1}.{j + 1}", tuple(pixel_to_world(px, resolution, h)[0])))
    if len(out) < 2:
        raise TrajectoryError(f"coverage: fewer than 2 points with open ground within {snap_m} m")
    return out


def plan(name, geometry: OrchardGeometry, cost, resolution, speed=DEFAULT_SPEED, rate=DEFAULT_RATE,
         seed=1, waypoints=None, snap_m=1.0, smooth_m=0.3, under_canopy=None, no_rows_reason="") -> Trajectory:
    """Plan a named trajectory (or one through `waypoints`, a list of labels) on a traversal cost
    map (canopy_mcl._core.traversal_cost of the map's canopy mask). A waypoint on an impassable
    pixel moves to the nearest passable one within snap_m (a named trajectory's lattice points
    within a quarter of the row spacing, if that is more); farther, TrajectoryError (a named
    trajectory leaves out its lattice points beyond the parcel instead, and those in open ground
    closed off from the ground most of its points share).

    under_canopy: a callable giving a cost map on which the robot may pass under crowns (not at
    their trunks): a segment whose path would detour more than DETOUR_FACTOR times its straight
    length (plus DETOUR_SLACK_M) around crowns that close an aisle is planned on it instead.

    geometry may be None (a map without rows, no_rows_reason says why): then only 'coverage'
    and waypoints in map metres ('X:Y') can be planned."""
    if not (speed > 0 and rate > 0):
        raise TrajectoryError(f"speed and rate must be > 0 (got {speed} m/s, {rate} Hz)")
    h = cost.shape[0]
    passable = np.isfinite(cost)
    points, snap_m = _labelled_points(name, geometry, cost, resolution, seed, waypoints, snap_m, no_rows_reason)
    pixels, named, skipped = _points_on_passable_ground(points, passable, resolution, snap_m, bool(waypoints))
    relaxed = None
    if len(pixels) < 2:
        raise TrajectoryError(f"trajectory '{name}': {len(pixels)} of its {len(points)} waypoints lie on passable "
                              f"ground in the image ({'; '.join(skipped[:2])})")
    if not waypoints:
        pixels, named, relaxed = _in_one_open_area(pixels, named, passable, under_canopy, skipped)
        if len(pixels) < 2:
            raise TrajectoryError(f"trajectory '{name}': no two of its waypoints can be reached from one another "
                                  f"({'; '.join(skipped[:2])})")
    path, kept = _segments(pixels, named, cost, resolution, under_canopy, relaxed, bool(waypoints))
    if len(path) < 2:
        raise TrajectoryError(f"trajectory '{name}': no passable way between its waypoints: canopies close them off")
    pixels = [pixels[k] for k in kept]
    named = [named[k] for k in kept]
    xy = _smooth(pixel_to_world(np.vstack(path), resolution, h), max(1, int(round(smooth_m / resolution))))
    world_wp = pixel_to_world(pixels, resolution, h)
    return Trajectory(name=name, poses=_sampled(xy, speed, rate), rate=rate,
                      waypoints=[(lab, float(x), float(y)) for lab, (x, y) in zip(named, world_wp)])


def _labelled_points(name, geometry, cost, resolution, seed, waypoints, snap_m, no_rows_reason):
    """[(label, (x, y))] the trajectory visits, and how far a point may move to passable ground."""
    if waypoints:
        points = []
        for label in waypoints:
            xy = parse_metres(label)
            if xy is None:
                row, col = parse_label(label, geometry)
                points.append((geometry.label(row, col), geometry.point(row, col)))
            else:
                points.append((f"{xy[0]:g}:{xy[1]:g}", np.array(xy)))
        if len(points) < 2:
            raise TrajectoryError(f"waypoints: {len(points)} given, at least 2 needed (a start and a goal)")
        return points, snap_m
    if name == "coverage":
        return coverage_waypoints(cost, resolution, None if geometry is None else geometry.direction), snap_m
    if geometry is None:
        raise TrajectoryError(f"trajectory '{name}' follows the orchard's rows, and this map has none "
                              f"({no_rows_reason or 'no planting lattice'}); 'coverage' and "
                              "--waypoints in map metres (X:Y) work on any map")
    points = [(geometry.label(r, c), geometry.point(r, c)) for r, c in lattice_waypoints(name, geometry, seed)]
    # A lattice point stands for an aisle (or a gap) at a tree: one under a crown that leans
    # into the aisle moves to the aisle's open ground, up to a quarter of the row spacing (it
    # stays in its own aisle). Points given by the user move snap_m at most.
    return points, max(snap_m, geometry.row_spacing / 4)


def _points_on_passable_ground(points, passable, resolution, snap_m, given):
    """(pixels, labels, reasons for the points left out). A named trajectory follows the parcel:
    its points beyond the parcel's edge (no headland in the image, no-data, an irregular
    outline) are left out; given waypoints are not."""
    pixels, named, skipped = [], [], []
    for label, xy in points:
        try:
            pixels.append(_waypoint_pixel(xy, label, passable, resolution, snap_m))
            named.append(label)
        except TrajectoryError as e:
            if given:
                raise
            skipped.append(str(e))
    return pixels, named, skipped


def _segments(pixels, named, cost, resolution, under_canopy, relaxed, given):
    """The planned pixel path between consecutive points ([segments], indices of the points it
    reaches). A segment that detours far around crowns closing an aisle is planned under them
    instead; a point that cannot be reached is an error for given waypoints, and skipped for a
    named trajectory."""
    path = [np.array([pixels[0]])]
    kept = [0]
    a, la = pixels[0], named[0]
    for k, (b, lb) in enumerate(zip(pixels[1:], named[1:]), start=1):
        if a == b:
            continue
        try:
            segment = _core.plan_path(cost, a, b)
        except RuntimeError:   # the core's: the goal cannot be reached
            segment = None
        straight = np.hypot(b[0] - a[0], b[1] - a[1])
        if under_canopy is not None and (segment is None or _length(segment) > DETOUR_FACTOR * straight +
                                         DETOUR_SLACK_M / resolution):
            relaxed = under_canopy() if relaxed is None else relaxed
            try:
                segment = _core.plan_path(relaxed, a, b)
            except (RuntimeError, ValueError):   # unreachable, or an end impassable there too
                pass
        if segment is None:
            if given:
                raise TrajectoryError(f"no passable way from {la} to {lb}: canopies close it off")
            continue   # a named trajectory goes on to its next point that can be reached
        path.append(segment[1:])
        kept.append(k)
        a, la = b, lb
    return path, kept


def _sampled(xy, speed, rate):
    """One pose per 1/rate s at `speed`, by arc length along the path (heading 0: vehicles.drive
    gives a robot's)."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    samples = np.arange(0.0, s[-1] + 1e-9, speed / rate)
    return np.column_stack([np.interp(samples, s, xy[:, 0]), np.interp(samples, s, xy[:, 1]),
                            np.zeros(len(samples))])
