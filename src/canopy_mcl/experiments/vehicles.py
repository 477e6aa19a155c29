"""How a vehicle drives a planned path: its pose at every step.

omni: the paper's virtual vehicle, which never turns (heading 0) and moves in any direction, so
the planned positions are its poses. diff: a differential-drive robot, which can only move
along its heading: it follows the path with pure pursuit (a lookahead point on the path, an arc
towards it), turning on the spot where the path turns sharply (the end of a row, a headland) or
doubles back on itself (a patrol's way back). Its positions leave the planned path a little at
corners (the arc cuts them), as a real robot's do.
"""
import math

import numpy as np

VEHICLES = ("omni", "diff")
DEFAULT_VEHICLE = "omni"


class DiffDrive:
    """A differential-drive robot's limits when it follows a path."""
    lookahead_m = 1.0          # pure pursuit's lookahead along the path
    turn_rate = 1.0            # rad/s, the fastest turn (on the spot and in an arc)
    turn_on_spot = math.pi / 4 # rad: a lookahead point further off the heading is turned to on the spot
    aligned = 0.05             # rad: a turn on the spot ends this close to the lookahead point
    cusp_cos = -0.5            # the path doubles back where its direction turns by more than 120 deg


def drive(trajectory, vehicle, model=DiffDrive):
    """The trajectory as `vehicle` drives it (a new Trajectory; 'omni' returns it unchanged)."""
    if vehicle == "omni":
        return trajectory
    if vehicle != "diff":
        raise ValueError(f"unknown vehicle '{vehicle}' (known: {', '.join(VEHICLES)})")
    from canopy_mcl.experiments.trajectories import Trajectory
    speed = trajectory.length / trajectory.duration if trajectory.duration > 0 else 0.0
    poses = diff_drive_poses(trajectory.poses[:, :2], speed, trajectory.rate, model)
    return Trajectory(name=trajectory.name, poses=poses, rate=trajectory.rate, waypoints=trajectory.waypoints)


def _legs(path, step, model):
    """The path split where it doubles back: [(first, last)] index ranges that share their ends."""
    k = max(1, int(round(0.5 / max(step, 1e-9))))
    n = len(path)
    cusps = []
    i = k
    while i < n - k:
        a, b = path[i] - path[i - k], path[i + k] - path[i]
        na, nb = np.hypot(*a), np.hypot(*b)
        if na > 0 and nb > 0 and a @ b / (na * nb) < model.cusp_cos:
            # the tip: the point farthest along the incoming direction among the candidates
            j = i
            while j + 1 < n - k:
                a2, b2 = path[j + 1] - path[j + 1 - k], path[j + 1 + k] - path[j + 1]
                n2a, n2b = np.hypot(*a2), np.hypot(*b2)
                if not (n2a > 0 and n2b > 0 and a2 @ b2 / (n2a * n2b) < model.cusp_cos):
                    break
                j += 1
            tip = i + int(np.argmax((path[i:j + 1] - path[i - k]) @ a))
            cusps.append(tip)
            i = j + k
        else:
            i += 1
    edges = [0] + cusps + [n - 1]
    return [(edges[m], edges[m + 1]) for m in range(len(edges) - 1) if edges[m + 1] > edges[m]]


def diff_drive_poses(path, speed, rate, model=DiffDrive):
    """Poses (N, 3) of a differential-drive robot following `path` ((M, 2) world metres, dense)
    at `speed` m/s, one per 1/rate s: pure pursuit along each leg, turns on the spot between
    legs and where the lookahead point lies more than model.turn_on_spot off the heading."""
    path = np.asarray(path, float)
    dt = 1.0 / rate
    step = speed * dt
    if len(path) < 2 or step <= 0:
        return np.column_stack([path[:1], np.zeros(1)])
    seg = np.hypot(*np.diff(path, axis=0).T)
    ds = float(np.median(seg[seg > 0])) if np.any(seg > 0) else step
    legs = _legs(path, ds, model)
    max_turn = model.turn_rate * dt
    x, y = path[0]
    first = path[min(len(path) - 1, legs[0][0] + max(1, int(model.lookahead_m / ds)))]
    theta = math.atan2(first[1] - y, first[0] - x)
    out = [(x, y, theta)]
    for begin, end in legs:
        pts = path[begin:end + 1]
        along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])   # arc length
        j = 0                         # progress: the path point nearest the robot, never back
        last = len(pts) - 1
        # progress looks as far ahead as the lookahead point: where the arc cuts a corner or a
        # curl of the path, the nearest point ahead is well along it
        reach = max(2, int(math.ceil((model.lookahead_m + 2 * step) / ds)) + 1)
        full_turn = int(math.ceil(2 * math.pi / max_turn)) + 1
        guard, spun = 0, 0
        spinning = False              # turning on the spot, until aligned with the lookahead point
        while True:
            guard += 1
            if guard > 100 * (len(pts) + 10) + 10 * full_turn:
                raise RuntimeError("diff-drive pursuit made no progress (a path it cannot follow)")
            if spun > full_turn:      # turned a whole circle without moving: skip ahead along the path
                j, spun = min(last, j + reach), 0
            window = pts[j:min(last, j + reach) + 1]
            j += int(np.argmin(np.hypot(window[:, 0] - x, window[:, 1] - y)))
            goal_dist = math.hypot(pts[last, 0] - x, pts[last, 1] - y)
            if j >= last - 1 and goal_dist <= step:
                break
            # the lookahead point: lookahead_m along the path from the progress point, or the
            # leg's end (along the path, not by distance from the robot: a robot off the path
            # near a curl would otherwise turn between two such points for ever)
            m = min(last, int(np.searchsorted(along, along[j] + model.lookahead_m)))
            target, at_end = pts[m], m == last
            alpha = _wrap(math.atan2(target[1] - y, target[0] - x) - theta)
            spinning = abs(alpha) > (model.aligned if spinning else model.turn_on_spot)
            if spinning:
                theta = _wrap(theta + math.copysign(min(abs(alpha), max_turn), alpha))
                out.append((x, y, theta))
                spun += 1
                continue
            spun = 0
            dist = math.hypot(target[0] - x, target[1] - y)
            # pure pursuit: the arc through the lookahead point; slower where it is tighter than
            # the turn rate allows at this speed
            kappa = 2 * math.sin(alpha) / max(dist, 1e-9)
            v = min(speed, goal_dist / dt) if at_end else speed
            if abs(kappa) * v * dt > max_turn:
                v = max_turn / (abs(kappa) * dt)
            turn = kappa * v * dt
            x += v * dt * math.cos(theta + turn / 2)
            y += v * dt * math.sin(theta + turn / 2)
            theta = _wrap(theta + turn)
            out.append((x, y, theta))
    return np.array(out)


def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi
