"""Pictures people look at: virtual scans drawn over images."""
import cv2
import numpy as np


def draw_scan(image, scan, origin_px, metres_per_pixel, mask=None):
    """The scan's beams (red to the hit, grey for no hit) and the vehicle (purple) over image."""
    out = image.copy()
    if mask is not None:
        tint = out.copy()
        tint[mask > 0] = (0.5 * tint[mask > 0] + (0, 127, 0)).astype(np.uint8)
        out = tint
    ox, oy = origin_px
    angles = scan["angle_min"] + scan["angle_increment"] * np.arange(len(scan["ranges"]))
    max_px = scan["range_max"] / metres_per_pixel
    for a, r in zip(angles, scan["ranges"]):
        if np.isnan(r):
            continue
        hit = np.isfinite(r)
        length = (r / metres_per_pixel) if hit else max_px
        end = (int(round(ox + length * np.cos(a))), int(round(oy - length * np.sin(a))))
        cv2.line(out, (int(round(ox)), int(round(oy))), end,
                 (0, 0, 255) if hit else (160, 160, 160), 1, cv2.LINE_AA)
        if hit:
            cv2.circle(out, end, 2, (0, 255, 255), -1, cv2.LINE_AA)
    cv2.circle(out, (int(round(ox)), int(round(oy))), 6, (217, 101, 43), -1, cv2.LINE_AA)
    return out


def draw_map_preview(image, map_image):
    """A canopy map's occupied outlines (red) over the image it was built from."""
    out = image.copy()
    out[map_image == 255] = (0, 0, 255)
    return out
