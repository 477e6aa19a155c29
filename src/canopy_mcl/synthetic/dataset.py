"""Write a synthetic orchard data set: snapshots, canopy masks, ground truth, an overview.

Layout of the output folder:
    ground_truth.yaml           everything known about the orchard (written last: its presence
                                marks a complete data set)
    snapshot_KK.jpg|png         top-view image K (BGR)
    snapshot_KK_canopy_mask.png ground-truth canopy mask of image K (255 = canopy)
    overview.png                all snapshots side by side, for a quick look
"""
import os
import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from typing import Callable, List, Optional

import cv2
import numpy as np
import yaml

from .conditions import SnapshotCondition, make_conditions
from .layout import Orchard, OrchardSpec, make_orchard, tree_label
from .noise import WorldNoise
from .render import Vehicle, render
from .view import View, compose_affine, snapshot_view

FORMAT_NAME = "canopy_mcl/synthetic_orchard"
FORMAT_VERSION = 1
MAP_RESOLUTION = 0.026     # m/px, the paper's 80 m snapshots
STREAM_RESOLUTION = 0.0157  # m/px, the paper's low-altitude video


@dataclass
class DatasetRequest:
    out_dir: str
    seed: int = 1
    snapshots: int = 4
    resolution: float = MAP_RESOLUTION
    spec: OrchardSpec = None
    vehicle: Optional[Vehicle] = None
    image_format: str = "jpg"
    jobs: int = 0              # parallel workers; 0 = one per core


def snapshot_views(orchard: Orchard, conds: List[SnapshotCondition], resolution: float):
    return [snapshot_view(orchard.extent, resolution, c.rotation_deg, c.translation, c.scale)
            for c in conds]


def _atomic_write_image(path: str, image: np.ndarray, params=()):
    root, ext = os.path.splitext(path)
    tmp = f"{root}.partial{ext}"
    if not cv2.imwrite(tmp, image, list(params)):
        raise IOError(f"could not write {path}")
    os.replace(tmp, path)


def _render_one(args):
    orchard, cond, view, vehicle, out_dir, image_format, threads = args
    cv2.setNumThreads(threads)
    t0 = time.perf_counter()
    noise = WorldNoise(orchard.seed, orchard.extent)
    res = render(orchard, cond, view, noise, vehicle=vehicle)
    image_name = f"{cond.name}.{image_format}"
    mask_name = f"{cond.name}_canopy_mask.png"
    params = (cv2.IMWRITE_JPEG_QUALITY, 92) if image_format == "jpg" else (cv2.IMWRITE_PNG_COMPRESSION, 1)
    _atomic_write_image(os.path.join(out_dir, image_name), res.image, params)
    _atomic_write_image(os.path.join(out_dir, mask_name), res.mask, (cv2.IMWRITE_PNG_COMPRESSION, 1))
    thumb_w = 640
    scale = thumb_w / res.image.shape[1]
    thumb = cv2.resize(res.image, (thumb_w, max(1, int(round(res.image.shape[0] * scale)))),
                       interpolation=cv2.INTER_AREA)
    mask_small = cv2.resize(res.mask, (thumb.shape[1], thumb.shape[0]), interpolation=cv2.INTER_AREA)
    return {
        "image": image_name, "mask": mask_name, "vehicle_px": res.vehicle_px,
        "vehicle_visible": res.vehicle_visible, "canopy_fraction": float(np.mean(res.mask > 0)),
        "seconds": time.perf_counter() - t0, "thumb": thumb, "mask_small": mask_small,
    }


def _overview(conds, results, path):
    tiles = []
    for cond, r in zip(conds, results):
        t = r["thumb"].copy()
        contours, _ = cv2.findContours((r["mask_small"] > 127).astype(np.uint8),
                                       cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(t, contours, -1, (0, 0, 255), 1)
        label = f"{cond.name}  {cond.season} {cond.hour:04.1f}h  sun {cond.sun_elevation_deg:.0f} deg"
        cv2.rectangle(t, (0, 0), (t.shape[1], 22), (0, 0, 0), -1)
        cv2.putText(t, label, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
        tiles.append(t)
    h = max(t.shape[0] for t in tiles)
    tiles = [cv2.copyMakeBorder(t, 0, h - t.shape[0], 0, 4, cv2.BORDER_CONSTANT, value=(255, 255, 255))
             for t in tiles]
    cols = min(4, len(tiles))
    rows = [np.hstack(tiles[i:i + cols] + [np.full_like(tiles[0], 255)] * (cols - len(tiles[i:i + cols])))
            for i in range(0, len(tiles), cols)]
    _atomic_write_image(path, np.vstack(rows))


def _plain(x):
    """Numpy scalars and tuples -> plain Python, so the YAML stays readable by anything."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


def _matrix(a) -> list:
    return [[round(float(x), 9) for x in row] for row in a]


def ground_truth(req: DatasetRequest, orchard: Orchard, conds, views: List[View], results) -> dict:
    spec = orchard.spec
    trunks_world = np.array([[t.x, t.y] for t in orchard.trees]).reshape(-1, 2)
    first = views[0].world_to_pixel
    snaps = []
    for cond, view, r in zip(conds, views, results):
        entry = {
            "name": cond.name, "image": r["image"], "canopy_mask": r["mask"],
            "size_px": [view.width, view.height],
            "world_to_pixel": _matrix(view.world_to_pixel),
            # pixel of this snapshot -> pixel of the first snapshot at the same resolution
            "to_first": _matrix(compose_affine(first, view.pixel_to_world)),
            "trunks_px": [[round(float(u), 3), round(float(v), 3)] for u, v in view.project(trunks_world)],
            "canopy_fraction": round(r["canopy_fraction"], 5),
        }
        entry.update(cond.to_dict())
        if req.vehicle is not None:
            entry["vehicle"] = {"pixel": [round(c, 3) for c in r["vehicle_px"]],
                                "visible_fraction": round(r["vehicle_visible"], 4)}
        snaps.append(entry)
    gt = {
        "format": FORMAT_NAME, "version": FORMAT_VERSION,
        "seed": req.seed,
        "resolution": req.resolution,
        "frame": "world: metres, x right (east), y up (north), origin at the bottom-left corner "
                 "of the first snapshot (map_server's map frame for that image)",
        "extent_m": [round(float(orchard.extent[0]), 4), round(float(orchard.extent[1]), 4)],
        "orchard": {**{k: v for k, v in asdict(spec).items() if k != "row_angle_deg"},
                    "row_angle_deg": round(float(np.rad2deg(orchard.row_angle)), 4),
                    "trees": len(orchard.trees),
                    "missing": [tree_label(r, i) for r, i in orchard.missing]},
        "trees": [{"label": t.label, "row": t.row, "index": t.index,
                   "x": round(t.x, 4), "y": round(t.y, 4),
                   "canopy_radius": round(t.radius, 4), "young": t.young} for t in orchard.trees],
        "snapshots": snaps,
    }
    if req.vehicle is not None:
        gt["vehicle"] = {"x": req.vehicle.x, "y": req.vehicle.y, "yaw": req.vehicle.yaw}
    return gt


# A snapshot's largest size: 200 Mpx is 600 MB of BGR, several times that while rendering.
MAX_SNAPSHOT_PIXELS = 200 * 10**6


def write_dataset(req: DatasetRequest, progress: Callable[[str], None] = print) -> dict:
    """Synthesize the orchard of `req` into req.out_dir and return its ground truth."""
    spec = req.spec or OrchardSpec()
    if req.image_format not in ("jpg", "png"):
        raise ValueError(f"image format must be jpg or png (got {req.image_format!r})")
    orchard = make_orchard(spec, req.seed)
    conds = make_conditions(req.snapshots, req.seed)
    views = snapshot_views(orchard, conds, req.resolution)
    largest = max(views, key=lambda v: v.width * v.height)
    if largest.width * largest.height > MAX_SNAPSHOT_PIXELS:
        raise ValueError(f"resolution {req.resolution:g} m/px makes a {largest.width} x {largest.height} px snapshot "
                         f"of the {orchard.extent[0]:.0f} x {orchard.extent[1]:.0f} m orchard, over the "
                         f"{MAX_SNAPSHOT_PIXELS // 10**6} Mpx limit (the paper's map altitude is "
                         f"{MAP_RESOLUTION} m/px)")
    created = not os.path.isdir(req.out_dir)
    os.makedirs(req.out_dir, exist_ok=True)
    try:
        return _write(req, spec, orchard, conds, views, progress)
    except BaseException:
        if created:   # nothing of a failed first run is left behind
            shutil.rmtree(req.out_dir, ignore_errors=True)
        raise


def _write(req, spec, orchard, conds, views, progress):
    gt_path = os.path.join(req.out_dir, "ground_truth.yaml")
    if os.path.exists(gt_path):
        os.remove(gt_path)  # the data set is incomplete until the new ground truth is written

    jobs = req.jobs or os.cpu_count() or 1
    jobs = max(1, min(jobs, len(conds)))
    threads = 1 if jobs > 1 else 0  # one OpenCV thread per worker; all cores for a single one
    tasks = [(orchard, c, v, req.vehicle, req.out_dir, req.image_format, threads)
             for c, v in zip(conds, views)]
    progress(f"orchard: {spec.rows} rows x {spec.trees_per_row} trees, {len(orchard.trees)} trees, "
             f"{orchard.extent[0]:.1f} x {orchard.extent[1]:.1f} m, "
             f"{views[0].width} x {views[0].height} px at {req.resolution} m/px, "
             f"ground cover: {spec.ground_cover}")
    results = [None] * len(tasks)
    if jobs == 1:
        for i, t in enumerate(tasks):
            results[i] = _render_one(t)
            progress(f"  [{i + 1}/{len(tasks)}] {conds[i].name} in {results[i]['seconds']:.1f} s")
    else:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("fork")) as pool:
            for done, (i, r) in enumerate(zip(range(len(tasks)), pool.map(_render_one, tasks)), 1):
                results[i] = r
                progress(f"  [{done}/{len(tasks)}] {conds[i].name} in {r['seconds']:.1f} s")

    _overview(conds, results, os.path.join(req.out_dir, "overview.png"))
    gt = ground_truth(req, orchard, conds, views, results)
    tmp = gt_path + ".partial"
    with open(tmp, "w") as f:
        yaml.safe_dump(_plain(gt), f, sort_keys=False, default_flow_style=None, width=120)
    os.replace(tmp, gt_path)
    return gt


def load_ground_truth(folder: str) -> dict:
    path = os.path.join(folder, "ground_truth.yaml")
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path} not found: not a synthetic orchard folder "
                                "(or its synthesis did not finish)")
    with open(path) as f:
        gt = yaml.safe_load(f)
    if not isinstance(gt, dict) or gt.get("format") != FORMAT_NAME:
        raise ValueError(f"{path} is not a {FORMAT_NAME} ground-truth file")
    return gt


def aisle_ends(gt: dict, lower_row: int):
    """World (x, y) of the first and last midpoints between row `lower_row` and the next, where
    both rows have a tree (index by index): an aisle of the ground truth's orchard."""
    lo = {t["index"]: t for t in gt["trees"] if t["row"] == lower_row}
    up = {t["index"]: t for t in gt["trees"] if t["row"] == lower_row + 1}
    mids = np.array([((lo[i]["x"] + up[i]["x"]) / 2, (lo[i]["y"] + up[i]["y"]) / 2)
                     for i in sorted(lo) if i in up])
    return mids[0], mids[-1]


def aisle_poses(gt: dict, speed=1.0, rate=30.0):
    """(N, 3) world poses along the aisle between the two middle rows, from a tree spacing before
    the first tree to one after the last, heading 0 (the paper's robot never turns), one per
    1/rate s at `speed` m/s."""
    first, last = aisle_ends(gt, gt["orchard"]["rows"] // 2 - 1)
    direction = (last - first) / np.linalg.norm(last - first)
    start = first - direction * gt["orchard"]["tree_spacing"]
    end = last + direction * gt["orchard"]["tree_spacing"]
    n = int(np.linalg.norm(end - start) / speed * rate)
    xy = start + np.outer(np.arange(n) * speed / rate, direction)
    return np.column_stack([xy, np.zeros(n)])
