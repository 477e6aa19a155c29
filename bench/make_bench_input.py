#!/usr/bin/python3
"""Write the perception benchmark's input: a 4000 x 3000 px crop of a synthetic orchard at
0.026 m/px (PNG, so that decoding artefacts do not differ between runs). Reused when present."""
import os
import sys

import cv2

from canopy_mcl.synthetic import DatasetRequest, OrchardSpec, write_dataset


def main(out):
    if os.path.exists(out):
        return 0
    folder = os.path.join(os.path.dirname(out), "orchard")
    gt = write_dataset(DatasetRequest(out_dir=folder, seed=3, snapshots=1, image_format="png",
                                      spec=OrchardSpec(rows=11, trees_per_row=15, row_angle_deg=5.0)),
                       progress=lambda s: None)
    img = cv2.imread(os.path.join(folder, gt["snapshots"][0]["image"]))
    h, w = img.shape[:2]
    if w < 4000 or h < 3000:
        raise SystemExit(f"orchard image {w} x {h} is smaller than 4000 x 3000")
    y0, x0 = (h - 3000) // 2, (w - 4000) // 2
    cv2.imwrite(out, img[y0:y0 + 3000, x0:x0 + 4000])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
