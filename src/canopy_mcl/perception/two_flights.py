"""One map from two flights: a later flight's image extracted as the map image was.

The later image is registered onto the map image's pixels (features and RANSAC, or taken as
aligned), takes the map's soil-hue decision, and has its colours matched to the map image's over
the ground both cover (colour_calibration.h) when that brings its canopy area closer to the
map's. A change of light is one curve per channel; a change of season is not (yellowing crowns
over unchanged soil), and curves fitted to it move soil and crowns alike, so both extractions
are made and the one that agrees better with the map's is kept.
"""
import os
from dataclasses import dataclass, field

import cv2
import numpy as np

from canopy_mcl import _core
from canopy_mcl.perception.evaluation import mask_iou
from canopy_mcl.perception.registration import register

COLOURS = ("auto", "matched", "own")   # auto: matched when that agrees better with the map


@dataclass
class Alignment:
    image: np.ndarray      # the later image on the map image's pixels
    valid: np.ndarray      # uint8, 255 where it has data there
    info: dict             # method ('auto' or 'none'), and for 'auto' inliers, residual_px, transform


IDENTITY = np.tile(np.arange(256, dtype=np.uint8), (3, 1))
FORMAT = "canopy_mcl/colour_calibration"


@dataclass
class Calibration:
    colours_matched: bool
    iou_own: float         # canopy-area IoU with the map's over the overlap, the image's own colours
    iou_matched: float     # ... its colours matched to the map image's (nan when not tried)
    curves: np.ndarray = field(default_factory=IDENTITY.copy)   # (3, 256) uint8: the curves applied

    def as_dict(self):
        return {"colours_matched": self.colours_matched, "iou_own": self.iou_own, "iou_matched": self.iou_matched}

    def __str__(self):
        tried = "" if np.isnan(self.iou_matched) else f", matched {self.iou_matched:.3f}"
        return (f"colours {'matched to the map image' if self.colours_matched else 'its own'} (canopy IoU with "
                f"the map: own {self.iou_own:.3f}{tried})")


def align(map_bgr, bgr, valid=None, registration="auto") -> Alignment:
    """`bgr` on `map_bgr`'s pixels. registration 'auto': features + RANSAC (RegistrationError
    names inliers and residual); 'none': already aligned (ValueError unless the same size)."""
    h, w = map_bgr.shape[:2]
    covered = np.full(bgr.shape[:2], 255, np.uint8) if valid is None else valid
    if registration == "none":
        if bgr.shape[:2] != (h, w):
            raise ValueError(f"registration 'none' needs images of the same size: map {w}x{h}, "
                             f"tracking {bgr.shape[1]}x{bgr.shape[0]}")
        return Alignment(bgr, covered, {"method": "none"})
    if registration != "auto":
        raise ValueError(f"registration must be 'auto' or 'none', got '{registration}'")
    reg = register(map_bgr, bgr)
    image = cv2.warpAffine(bgr, reg.transform, (w, h), flags=cv2.INTER_LINEAR)
    # where the later image does not reach, after the warp, it has no data
    aligned_valid = cv2.warpAffine(covered, reg.transform, (w, h), flags=cv2.INTER_NEAREST,
                                   borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return Alignment(image, aligned_valid, {"method": "auto", "inliers": int(reg.inliers),
                                            "residual_px": float(reg.residual_px),
                                            "transform": np.asarray(reg.transform).tolist()})


def extract_like_map(map_extraction, map_bgr, aligned: Alignment, resolution, colours="auto"):
    """(extraction, Calibration) of the aligned later image, calibrated to the map's extraction
    (map_extraction: extract_canopies of map_bgr). colours: 'auto', 'matched' or 'own'."""
    if colours not in COLOURS:
        raise ValueError(f"colours must be one of {', '.join(COLOURS)}, got '{colours}'")
    hue = "on" if map_extraction.soil_hue_used else "off"
    overlap = (map_extraction.valid > 0) & (aligned.valid > 0)

    def extract(image):
        ex = _core.extract_canopies(image, resolution, valid=aligned.valid, soil_hue=hue)
        return ex, mask_iou(map_extraction.mask * overlap, ex.mask * overlap)

    own, iou_own = (None, float("nan")) if colours == "matched" else extract(aligned.image)
    if colours == "own":
        return own, Calibration(False, iou_own, float("nan"))
    curves = _core.colour_curves(aligned.image, map_bgr, aligned.valid, map_extraction.valid)
    matched, iou_matched = extract(_core.apply_colour_curves(aligned.image, curves, aligned.valid))
    if colours == "matched" or iou_matched > iou_own:
        return matched, Calibration(True, iou_own, iou_matched, curves)
    return own, Calibration(False, iou_own, iou_matched)


def write_calibration(path, calibration: Calibration, reference=""):
    """The calibration as the file the VirtualScanNodelet reads (~colour_calibration;
    colour_calibration.h): written whole or not at all."""
    import yaml
    from canopy_mcl.atomic import write_bytes
    doc = {"format": FORMAT, "version": 1, "reference": os.path.basename(reference),
           "colours_matched": bool(calibration.colours_matched),
           "curves": {name: [int(v) for v in calibration.curves[k]] for k, name in enumerate(("blue", "green", "red"))}}
    text = ("# a later flight's colours put in the map image's (extract_canopies --reference)\n" +
            yaml.safe_dump(doc, default_flow_style=None, sort_keys=False, width=100))
    write_bytes(path, text.encode())
