"""Experiments on real orchard images, end to end through run_experiment:
the resolution and the valid area read from the GeoTIFF, the orchard's lattice found, the
paper's wide passage planned on the parcel, the canopies localized from global initialisation.
Skipped without ../shared/data/real. The full table (eight images, every trajectory, the map
image and the map image under other light) is bench/accuracy/real_image_experiments.py's."""
import json
import os
import subprocess

import cv2
import pytest

from canopy_mcl.perception.evaluation import other_light, rotated_in_fill
from canopy_mcl.perception.imagery import read_top_view

SCRIPTS = os.path.join(os.path.dirname(__file__), "..", "..", "scripts")


def run_experiment(*args):
    return subprocess.run(["/usr/bin/python3", os.path.join(SCRIPTS, "run_experiment"), *map(str, args)],
                          capture_output=True, text=True, timeout=900)


# The in-band rate a parcel reaches depends on how long the global search takes: measured, under
# a second on both parcels in either light, of 177 and 278 m passages (docs/experiments.md, Real
# imagery). Once converged the canopies stay within 0.3 m.
@pytest.mark.parametrize("parcel, light, in_band", [("olive_puglia_59", "same", 0.9), ("olive_puglia_6", "same", 0.9),
                                                    ("olive_puglia_6", "other", 0.9),
                                                    # grey crowns on bright soil under a warmer light:
                                                    # the tracking image takes the map's soil-hue
                                                    # decision (it split the crowns into 298 trees)
                                                    ("olive_puglia_59", "other", 0.9)])
def test_the_canopies_localize_on_a_real_parcel(real_data, tmp_path, parcel, light, in_band):
    image = os.path.join(real_data, f"{parcel}.tif")
    tracking = image
    if light == "other":
        # the same parcel under other light, its no-data kept (a JPEG has no nodata value)
        view = read_top_view(image)
        tracking = str(tmp_path / "other_light.png")
        cv2.imwrite(tracking, other_light(view.bgr, view.valid))
    out = tmp_path / "wide"
    p = run_experiment("--map-image", image, "--tracking-image", tracking, "--registration", "none",
                       "--trajectory", "wide_passage", "--instance", "canopies", "--repetitions", 3, "--out", out)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "resolution 0.2 m/px read from the file" in p.stdout
    m = json.loads((out / "metrics.json").read_text())["canopies"]
    print(f"{parcel}, {light} light, wide passage: {m}")
    assert m["convergence_rate"] == 1.0, m
    assert m["in_band_rate"] >= in_band, m
    assert m["error_after_settling"] < 0.3, m


def test_a_rotated_parcel_whose_fill_a_colour_correction_darkened_localizes(real_data, tmp_path):
    # The parcel turned 12 degrees in a larger raster with white fill, and the second flight's
    # image colour-corrected whole, fill and all (beige, not white): the fill is still no-data
    # (valid_area.h). Before, it counted as ground, moved the vegetation threshold from -30 to
    # -74 and the canopies never converged (in-band 0.00).
    view = read_top_view(os.path.join(real_data, "olive_puglia_6.tif"))
    bgr = view.bgr.copy()
    bgr[view.valid == 0] = 255
    rotated = rotated_in_fill(bgr, 12)
    map_image, tracking = str(tmp_path / "map.png"), str(tmp_path / "tracking.jpg")
    cv2.imwrite(map_image, rotated)
    darkened = other_light(rotated)
    assert darkened[0, 0].tolist() != [255, 255, 255]
    cv2.imwrite(tracking, darkened, [cv2.IMWRITE_JPEG_QUALITY, 95])
    out = tmp_path / "narrow"
    p = run_experiment("--map-image", map_image, "--tracking-image", tracking, "--resolution", view.resolution,
                       "--trajectory", "narrow_passage", "--instance", "canopies", "--repetitions", 3, "--out", out)
    assert p.returncode == 0, p.stderr[-2000:]
    m = json.loads((out / "metrics.json").read_text())["canopies"]
    assert m["convergence_rate"] == 1.0 and m["in_band_rate"] >= 0.9, m
