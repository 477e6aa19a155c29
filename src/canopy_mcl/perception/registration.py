"""Registration of a tracking snapshot to the map snapshot (the original matched trunks by hand).

ORB features on both images, their two nearest Hamming neighbours from FLANN's LSH index with
Lowe's ratio test, and a similarity transform (rotation, translation, uniform scale) fitted with
RANSAC by OpenCV's estimateAffinePartial2D; found on a downscaled pair for speed, then scaled
back. The LSH index (OpenCV's suggested parameters) finds the same transform as brute force, to
0.3 px at the image corners on the default campaign's pairs, in a fifth of the time: brute force
over 20000 x 20000 descriptors was two thirds of preparing a pair. Where the index's matches do
not make a transform, brute force's are tried before the pair is refused.
"""
from dataclasses import dataclass

import cv2
import numpy as np


class RegistrationError(ValueError):
    """The images do not register: too few matches or inliers, or a large residual."""


@dataclass
class Registration:
    transform: np.ndarray   # 2x3: tracking pixel -> map pixel (full resolution)
    inliers: int
    matches: int
    residual_px: float      # RMS reprojection error of the inliers, full-resolution pixels


_FLANN_INDEX_LSH = 6
_LSH_SEED = 1


def _vegetation(img_small_bgr):
    """Canopy texture belongs to the trees and stays; shadows and light move between snapshots:
    look for features on vegetation (the paper's green band, widened by a few pixels)."""
    hsv = cv2.cvtColor(img_small_bgr, cv2.COLOR_BGR2HSV)
    band = cv2.inRange(hsv, (25, 13, 0), (105, 255, 255))
    return cv2.dilate(band, np.ones((5, 5), np.uint8))


def register(map_bgr, tracking_bgr, work_px=2400, max_residual_px=3.0, min_inliers=30) -> Registration:
    """Similarity transform taking tracking-image pixels to map-image pixels.

    Raises RegistrationError (naming the cause and the residual) when the pair does not register.
    """
    scale = min(1.0, work_px / max(map_bgr.shape[:2]), work_px / max(tracking_bgr.shape[:2]))

    def prepare(img):
        small = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA) if scale < 1 else img
        g = cv2.createCLAHE(clipLimit=2.0, tileGridSize=(8, 8)).apply(cv2.cvtColor(small, cv2.COLOR_BGR2GRAY))
        veg = _vegetation(small)
        return g, (veg if cv2.countNonZero(veg) > 0.02 * veg.size else None)

    orb = cv2.ORB_create(nfeatures=20000)
    g_m, mask_m = prepare(map_bgr)
    g_t, mask_t = prepare(tracking_bgr)
    kp_m, des_m = orb.detectAndCompute(g_m, mask_m)
    kp_t, des_t = orb.detectAndCompute(g_t, mask_t)
    if des_m is None or des_t is None or len(kp_m) < min_inliers or len(kp_t) < min_inliers:
        raise RegistrationError("too few image features to register (textureless or empty images?)")
    try:
        return _fit(kp_t, des_t, kp_m, des_m, _lsh_matcher(), scale, max_residual_px, min_inliers)
    except RegistrationError:
        # The index is approximate: where its matches do not make a transform, brute force's
        # exact ones may (a hard pair costs a few seconds more; an unrelated one fails as before).
        return _fit(kp_t, des_t, kp_m, des_m, cv2.BFMatcher(cv2.NORM_HAMMING), scale, max_residual_px,
                    min_inliers)


def _lsh_matcher():
    # The index's hash functions are drawn from the thread's OpenCV RNG: seeded, so that a pair
    # registers the same way whatever ran in the process before.
    cv2.setRNGSeed(_LSH_SEED)
    return cv2.FlannBasedMatcher(dict(algorithm=_FLANN_INDEX_LSH, table_number=6, key_size=12,
                                      multi_probe_level=1), dict(checks=32))


def _fit(kp_t, des_t, kp_m, des_m, matcher, scale, max_residual_px, min_inliers) -> Registration:
    """The similarity transform from the ratio-tested matches of `matcher`, at full resolution."""
    pairs = matcher.knnMatch(des_t, des_m, k=2)
    good = [p[0] for p in pairs if len(p) == 2 and p[0].distance < 0.8 * p[1].distance]
    if len(good) < min_inliers:
        raise RegistrationError(f"only {len(good)} feature matches between the images "
                                f"(need {min_inliers}): not the same orchard, or too different")
    src = np.float32([kp_t[m.queryIdx].pt for m in good])
    dst = np.float32([kp_m[m.trainIdx].pt for m in good])
    a, mask = cv2.estimateAffinePartial2D(src, dst, method=cv2.RANSAC,
                                          ransacReprojThreshold=max(1.0, 2.0 * scale * 4),
                                          maxIters=5000, confidence=0.999)
    if a is None:
        raise RegistrationError("RANSAC found no consistent transform between the images")
    inl = mask.ravel().astype(bool)
    # back to full resolution: p_full = p_work / scale (pixel centres at half-integers)
    full = a.copy()
    full[:, 2] /= scale
    pred = src[inl] @ a[:, :2].T + a[:, 2]
    residual = float(np.sqrt(np.mean(np.sum((pred - dst[inl]) ** 2, axis=1)))) / scale
    reg = Registration(transform=full, inliers=int(inl.sum()), matches=len(good), residual_px=residual)
    if reg.inliers < min_inliers or residual > max_residual_px:
        raise RegistrationError(f"the images do not register: {reg.inliers} inliers of {len(good)} "
                                f"matches, residual {residual:.2f} px (limit {max_residual_px})")
    return reg
