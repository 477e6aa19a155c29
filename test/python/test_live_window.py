"""The live path (VirtualScanNodelet) extracts canopies only in the window its scan reaches
(extract_canopies_around): its scans must be the whole frame's."""
import os

import cv2
import numpy as np

from canopy_mcl import _core

FRAME = (1080, 1920)   # a 1080p stream


def test_scans_from_the_window_are_the_whole_frames(default_orchard):
    folder, gt = default_orchard
    img = cv2.imread(os.path.join(folder, gt["snapshots"][1]["image"]))
    res = gt["resolution"]
    reach = (6.5 + _core.scan_window_margin_m) / res
    h, w = FRAME
    rng = np.random.default_rng(0)
    diffs, validity_changed, frames = [], 0, 0
    while frames < 20:
        u = int(rng.uniform(w / 2, img.shape[1] - w / 2))
        v = int(rng.uniform(h / 2, img.shape[0] - h / 2))
        frame = np.ascontiguousarray(img[v - h // 2:v + h // 2, u - w // 2:u + w // 2])
        o = ((w - 1) / 2, (h - 1) / 2)
        whole = _core.extract_canopies(frame, res).mask
        if whole[h // 2, w // 2]:
            continue   # under a canopy: no scan
        window = _core.extract_canopies_around(frame, o[0], o[1], reach, res).mask
        a = _core.virtual_scan(whole, o[0], o[1], res)["ranges"]
        b = _core.virtual_scan(window, o[0], o[1], res)["ranges"]
        both = np.isfinite(a) & np.isfinite(b)
        validity_changed += int(np.sum(np.isfinite(a) != np.isfinite(b)))
        diffs.extend(np.abs(a[both] - b[both]))
        frames += 1
    diffs = np.array(diffs)
    print(f"{frames} frames: {len(diffs)} beams, |dr| > 5 cm in {np.mean(diffs > 0.05):.3f}, "
          f"95th percentile {np.percentile(diffs, 95):.3f} m, {validity_changed} beams valid in one only")
    assert len(diffs) > 1000
    assert np.percentile(diffs, 95) <= 0.05 and np.mean(diffs > 0.05) < 0.05
    assert validity_changed < 0.01 * len(diffs)
