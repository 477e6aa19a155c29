"""Scoring perception against ground truth: tree detection (precision, recall, F1) and masks."""
import json
from dataclasses import dataclass

import numpy as np


@dataclass
class DetectionScore:
    true_positives: int
    detections: int
    truths: int

    @property
    def precision(self) -> float:
        return self.true_positives / self.detections if self.detections else 0.0

    @property
    def recall(self) -> float:
        return self.true_positives / self.truths if self.truths else 0.0

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r else 0.0

    def __str__(self):
        return (f"P {self.precision:.3f} R {self.recall:.3f} F1 {self.f1:.3f} "
                f"({self.true_positives} of {self.detections} detections match {self.truths} trees)")


def match_detections(detected, truth, max_distance) -> DetectionScore:
    """One-to-one matching, nearest pairs first: of all (detection, truth) pairs within
    max_distance (same unit as the points), the closest is matched, both leave, and so on. A
    matched detection is a true positive (the scoring rule docs/perception.md states, so that figures compare)."""
    detected = np.asarray(detected, float).reshape(-1, 2)
    truth = np.asarray(truth, float).reshape(-1, 2)
    if not len(detected) or not len(truth):
        return DetectionScore(0, len(detected), len(truth))
    from scipy.spatial import cKDTree
    pairs = cKDTree(detected).sparse_distance_matrix(cKDTree(truth), max_distance, output_type="ndarray")
    order = np.lexsort((pairs["j"], pairs["i"], pairs["v"]))   # by distance; ties by index
    used_d = np.zeros(len(detected), bool)
    used_t = np.zeros(len(truth), bool)
    tp = 0
    for k in order:
        i, j = pairs["i"][k], pairs["j"][k]
        if not used_d[i] and not used_t[j]:
            used_d[i] = used_t[j] = True
            tp += 1
    return DetectionScore(tp, len(detected), len(truth))


def mask_iou(a, b) -> float:
    a, b = np.asarray(a) > 0, np.asarray(b) > 0
    union = np.count_nonzero(a | b)
    return np.count_nonzero(a & b) / union if union else 1.0


def polygon_centroid(points) -> np.ndarray:
    """Area centroid of a simple polygon (N x 2)."""
    p = np.asarray(points, float)
    x, y = p[:, 0], p[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    area = cross.sum() / 2.0
    if abs(area) < 1e-12:
        return p.mean(axis=0)
    return np.array([((x + x1) * cross).sum(), ((y + y1) * cross).sum()]) / (6.0 * area)


def label_studio_polygons(path, width, height):
    """Polygons (pixels, N x 2 each) of a Label Studio export whose points are in percent."""
    with open(path) as f:
        tasks = json.load(f)
    polygons = []
    for task in tasks if isinstance(tasks, list) else [tasks]:
        for annotation in task.get("annotations", []):
            for result in annotation.get("result", []):
                points = result.get("value", {}).get("points")
                if points:
                    polygons.append(np.asarray(points, float) * [width / 100.0, height / 100.0])
    if not polygons:
        raise ValueError(f"{path}: no polygon annotations found")
    return polygons


def yolo_polygons(path, width, height):
    """Polygons (pixels, N x 2 each) of a YOLO segmentation label file: one object per line,
    the class then x y pairs normalised to the image's width and height."""
    polygons = []
    with open(path) as f:
        for line_no, line in enumerate(f, start=1):
            fields = line.split()
            if not fields:
                continue
            if len(fields) < 7 or len(fields) % 2 == 0:
                raise ValueError(f"{path}:{line_no}: expected a class and at least 3 x y pairs")
            polygons.append(np.asarray(fields[1:], float).reshape(-1, 2) * [width, height])
    if not polygons:
        raise ValueError(f"{path}: no polygons")
    return polygons


def mask_components(mask):
    """Centroids (pixels, x y) of the connected components (8-connected) of a mask: the
    detections the scoring rule counts."""
    import cv2
    n, _, _, centroids = cv2.connectedComponentsWithStats((np.asarray(mask) > 0).astype(np.uint8), connectivity=8)
    return centroids[1:].reshape(-1, 2)


def lattice_tree_count(image, metres_per_pixel, search_radius_m=15.0):
    """Trees of a regularly planted parcel counted without segmenting anything.

    The planting lattice shows as peaks in the autocorrelation of the image's luminance: the two
    strongest non-collinear peaks within search_radius_m are the lattice vectors, their cross
    product the ground area per tree, and the parcel (pixels that are not no-data white or black)
    divided by it the number of planting positions. Gaps in the planting make it an upper bound.
    Returns (count, cell_area_m2, (v1, v2) in metres).
    """
    import cv2
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY).astype(np.float64)
    valid = (image.min(axis=2) < 250) & (image.max(axis=2) > 5)
    gray[~valid] = gray[valid].mean()
    gray -= gray.mean()
    spectrum = np.fft.fft2(gray)
    ac = np.fft.fftshift(np.real(np.fft.ifft2(spectrum * np.conj(spectrum))))
    cy, cx = np.array(ac.shape) // 2
    ac /= ac[cy, cx]
    r = int(search_radius_m / metres_per_pixel)
    win = ac[cy - r:cy + r + 1, cx - r:cx + r + 1].astype(np.float32)
    local_max = win >= cv2.dilate(win, np.ones((7, 7), np.uint8))
    ys, xs = np.nonzero(local_max)
    peaks = [(win[y, x], np.array([x - r, y - r], float)) for y, x in zip(ys, xs)
             if (x - r, y - r) != (0, 0) and np.hypot(x - r, y - r) > 3]
    peaks.sort(key=lambda p: -p[0])
    v1 = peaks[0][1]
    v2 = next(v for _, v in peaks[1:]
              if abs(v1[0] * v[1] - v1[1] * v[0]) > 0.5 * np.linalg.norm(v1) * np.linalg.norm(v))
    cell_px = abs(v1[0] * v2[1] - v1[1] * v2[0])
    cell_m2 = cell_px * metres_per_pixel ** 2
    count = valid.sum() / cell_px
    return count, cell_m2, (v1 * metres_per_pixel, v2 * metres_per_pixel)


def transform_offsets(estimated, truth, points):
    """Distances between points mapped by two 2x3 affine transforms (e.g. a registration and its
    ground truth), one per point."""
    p = np.asarray(points, float).reshape(-1, 2)
    a, b = np.asarray(estimated, float), np.asarray(truth, float)
    return np.linalg.norm(p @ a[:, :2].T + a[:, 2] - (p @ b[:, :2].T + b[:, 2]), axis=1)


def polygon_bounds(polygons):
    """(low, high) corners (x, y) of the box around all polygons."""
    pts = np.vstack(polygons)
    return pts.min(axis=0), pts.max(axis=0)


def score_trees(trees_mask, polygons, metres_per_pixel, max_distance_m=1.5, inside=None):
    """The tree-detection score: each 8-connected component of `trees_mask` is one
    detection, a true positive when its centroid lies within max_distance_m of a labelled
    crown's centroid that no nearer detection took. `inside` = (low, high) pixel box: only
    detections whose centroid falls inside it count (labels that cover part of an image)."""
    found = mask_components(trees_mask)
    if inside is not None:
        lo, hi = inside
        found = found[np.all((found >= lo) & (found <= hi), axis=1)]
    truth = np.array([polygon_centroid(p) for p in polygons]).reshape(-1, 2)
    return match_detections(found * metres_per_pixel, truth * metres_per_pixel, max_distance_m)


def label_offset(bgr, polygons, max_shift_px=6.0, step_px=0.5, blur_px=1.0):
    """How far a set of labels is off the image it was drawn on: the shift (dx, dy) in pixels
    which, added to every polygon, puts the outlines on the strongest luminance edges (the mean
    gradient magnitude along them, over shifts up to max_shift_px in steps of step_px). It uses
    the image alone, not a detector, so it says whether a score is limited by the labels: a
    crown's centroid sits where its label says only if the label sits on the crown."""
    import cv2
    from scipy.ndimage import map_coordinates
    grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY) if bgr.ndim == 3 else bgr
    grey = cv2.GaussianBlur(grey.astype(np.float32), (0, 0), blur_px)
    gradient = np.hypot(cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1))
    points = []
    for polygon in polygons:   # each outline sampled every half pixel
        p = np.asarray(polygon, float)
        for a, b in zip(p, np.roll(p, -1, axis=0)):
            k = max(int(np.ceil(2 * np.linalg.norm(b - a))), 1)
            points.append(a + (b - a) * (np.arange(k)[:, None] / k))
    if not points:
        raise ValueError("label_offset: no polygons")
    points = np.vstack(points)
    shifts = np.arange(-max_shift_px, max_shift_px + step_px / 2, step_px)
    best, best_shift = -1.0, (0.0, 0.0)
    for dy in shifts:
        for dx in shifts:
            strength = map_coordinates(gradient, [points[:, 1] + dy, points[:, 0] + dx], order=1, mode="nearest").mean()
            # ties go to the smaller shift: the labels are not moved for nothing
            if strength > best + 1e-9 or (abs(strength - best) <= 1e-9 and np.hypot(dx, dy) < np.hypot(*best_shift)):
                best, best_shift = strength, (float(dx), float(dy))
    return best_shift


def total_score(scores):
    """Scores aggregated over all crowns of a set (not averaged per image)."""
    return DetectionScore(sum(s.true_positives for s in scores), sum(s.detections for s in scores),
                          sum(s.truths for s in scores))


def other_light(bgr, valid=None, exposure=0.75, warmth=0.08, blur_px=0.7, jpeg_quality=70):
    """The same image under other light, as a second flight would see it: darker exposure, a
    warmer white balance (red up, blue down by `warmth`), a slight blur and JPEG compression.
    No-data (outside `valid`) is left as it is: it is fill, not imagery."""
    import cv2
    f = bgr.astype(np.float32) * exposure
    f[..., 2] *= 1.0 + warmth
    f[..., 0] *= 1.0 - warmth
    out = np.clip(f, 0, 255).astype(np.uint8)
    if blur_px > 0:
        out = cv2.GaussianBlur(out, (0, 0), blur_px)
    ok, data = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
    out = cv2.imdecode(data, cv2.IMREAD_COLOR)
    if valid is not None:
        out[valid == 0] = bgr[valid == 0]
    return out


def rotated_in_fill(bgr, degrees, fill=(255, 255, 255)):
    """The image turned by `degrees` (counter-clockwise) inside a raster large enough to hold it
    whole, the corners filled with `fill`: a parcel as a GIS export pads a rotated block."""
    import cv2
    h, w = bgr.shape[:2]
    turn = cv2.getRotationMatrix2D((w / 2, h / 2), degrees, 1.0)
    size = (int(h * abs(turn[0, 1]) + w * abs(turn[0, 0])), int(h * abs(turn[0, 0]) + w * abs(turn[0, 1])))
    turn[:, 2] += np.array(size) / 2 - np.array([w, h]) / 2
    return cv2.warpAffine(bgr, turn, size, flags=cv2.INTER_LINEAR, borderValue=fill)
