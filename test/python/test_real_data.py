"""Canopy extraction on real orchard imagery (../shared/data/real; skipped when absent)."""
import os

import cv2
import numpy as np
import pytest

from canopy_mcl import _core
from canopy_mcl.evaluation import (label_studio_polygons, mask_iou, match_detections,
                                   polygon_centroid)

GEOSAM_RESOLUTION = 0.233  # m/px, shared/data/README.md


def geosam_score(real_data, mode):
    img = cv2.imread(os.path.join(real_data, "geosam2_google_small_orchard.tif"))
    h, w = img.shape[:2]
    polygons = label_studio_polygons(
        os.path.join(real_data, "geosam2_google_small_orchard_ground_truth.json"), w, h)
    truth = np.array([polygon_centroid(p) for p in polygons])
    # only the inner trees are annotated: score inside the annotated crowns' bounding box
    lo, hi = np.vstack(polygons).min(axis=0), np.vstack(polygons).max(axis=0)
    result = _core.extract_canopies(img, GEOSAM_RESOLUTION, mode=mode)
    found = np.array([c["centroid_px"] for c in result["canopies"]]).reshape(-1, 2)
    inside = found[np.all((found >= lo) & (found <= hi), axis=1)]
    return match_detections(inside * GEOSAM_RESOLUTION, truth * GEOSAM_RESOLUTION, 1.5)


def test_auto_mode_detects_the_trees_of_a_grassed_orchard(real_data, record_property):
    auto = geosam_score(real_data, "auto")
    paper = geosam_score(real_data, "paper")
    print(f"geosam2 small orchard, tree detection: auto {auto}; paper {paper}")
    for name, s in (("auto", auto), ("paper", paper)):
        record_property(f"geosam_{name}_precision", round(s.precision, 3))
        record_property(f"geosam_{name}_recall", round(s.recall, 3))
        record_property(f"geosam_{name}_f1", round(s.f1, 3))
    assert auto.f1 >= 0.9, str(auto)
    # the paper's fixed band joins grass and trees into one region here
    assert paper.f1 < 0.2, str(paper)


@pytest.mark.parametrize("cover", ["soil", "grass"])
def test_auto_mode_is_at_least_as_good_as_the_paper_on_synthetic_orchards(cover, default_orchard,
                                                                          grass_orchard,
                                                                          record_property):
    folder, gt = default_orchard if cover == "soil" else grass_orchard
    scores = {"paper": [], "auto": []}
    for snap in gt["snapshots"]:
        img = cv2.imread(os.path.join(folder, snap["image"]))
        truth = cv2.imread(os.path.join(folder, snap["canopy_mask"]), cv2.IMREAD_GRAYSCALE)
        for mode in scores:
            mask = _core.extract_canopies(img, gt["resolution"], mode=mode)["mask"]
            scores[mode].append(mask_iou(mask, truth))
    print(f"synthetic {cover}: IoU paper {np.round(scores['paper'], 3)}, auto {np.round(scores['auto'], 3)}")
    record_property(f"synthetic_{cover}_iou", {m: [round(x, 3) for x in v] for m, v in scores.items()})
    if cover == "soil":
        assert min(scores["auto"]) >= 0.9 and min(scores["paper"]) >= 0.9
    else:
        assert np.mean(scores["auto"]) > np.mean(scores["paper"]) + 0.05


def test_scale_calibration_on_a_real_canopy_map(real_data):
    # The CearLab map's YAML says 0.0125 m/px, a placeholder; the orchard's spacing (7.1 m rows,
    # 5.9 m trees) implies "roughly 0.05 m/px" (shared/data/README.md). Measured by hand on the
    # map: tree lines about 122 px apart, trees about 96 px apart in a line -> 0.058-0.061.
    from canopy_mcl.calibration import calibrate_scale
    pgm = cv2.imread(os.path.join(real_data, "cearlab_maps", "map_canopies.pgm"), cv2.IMREAD_GRAYSCALE)
    green = np.zeros(pgm.shape + (3,), np.uint8)
    green[:] = (70, 95, 135)          # soil
    green[pgm > 0] = (40, 120, 70)    # canopy
    est = calibrate_scale(green, 7.1, 5.9, guess=0.05, mode="paper")
    print(f"cearlab map: {est['metres_per_pixel']:.4f} m/px (rows {est['row_spacing_px']:.0f} px, "
          f"trees {est['tree_spacing_px']:.0f} px apart)")
    assert 0.054 < est["metres_per_pixel"] < 0.066
    assert abs(7.1 / est["row_spacing_px"] - 5.9 / est["tree_spacing_px"]) < 0.008, \
        "both ratios agree when rows and trees were told apart correctly"


def test_olive_grove_map_counts_its_trees(real_data, tmp_path):
    # A dense olive grove where many crowns touch: with separate_touching each crown is a canopy.
    # The count to match is made by other means: the planting lattice from the image's
    # autocorrelation (no segmentation), parcel area / area per tree.
    from canopy_mcl.evaluation import lattice_tree_count
    from canopy_mcl.drawing import draw_map_preview
    img = cv2.imread(os.path.join(real_data, "olive_puglia_229.tif"))
    lattice, cell_m2, (v1, v2) = lattice_tree_count(img, 0.20)
    merged = _core.extract_canopies(img, 0.20)
    split = _core.extract_canopies(img, 0.20, separate_touching=True)
    built = _core.build_canopy_map(split["mask"], 0.20, str(tmp_path / "olive"))
    picture = os.path.join(os.environ.get("CANOPY_MCL_TEST_OUTPUT", str(tmp_path)), "olive_puglia_229_map.png")
    os.makedirs(os.path.dirname(picture), exist_ok=True)
    cv2.imwrite(picture, draw_map_preview(img, built["image"]))
    print(f"olive grove: {built['canopies']} canopies in the map ({len(merged['canopies'])} without "
          f"separating touching crowns); lattice count {lattice:.0f} (cell {cell_m2:.1f} m^2, "
          f"vectors {np.round(v1, 2)} m, {np.round(v2, 2)} m); picture {picture}")
    assert abs(built["canopies"] - lattice) <= 0.1 * lattice
