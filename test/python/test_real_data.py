"""Canopy extraction on real orchard imagery (../shared/data/real; skipped when absent).

Scored by the rule docs/perception.md states: one detection per connected component of the extraction's tree mask,
a true positive when its centroid is within 1.5 m of a labelled crown's centroid that no nearer
detection took; precision, recall and F1 over all crowns of a set."""
import functools
import os

import cv2
import numpy as np
import pytest

from canopy_mcl import _core
from canopy_mcl.perception.evaluation import (label_offset, label_studio_polygons, mask_components, mask_iou,
                                              match_detections, other_light, polygon_bounds, polygon_centroid,
                                              score_trees, total_score, yolo_polygons)
from canopy_mcl.perception.imagery import read_top_view
from canopy_mcl.perception.two_flights import align, extract_like_map

PUGLIA = (229, 6, 27, 59, 156, 501, 611)


def moved_onto_edges(bgr, polygons):
    """The labels moved by label_offset onto the image's edges: scored against them, a
    detection shows how much of its score the labels' own offset costs."""
    shift = label_offset(bgr, polygons)
    return [p + shift for p in polygons]


@functools.lru_cache(maxsize=1)
def puglia_parcels(real_data):
    """{parcel: (view, labelled crown polygons, trees mask)}: each parcel read and extracted once
    for all the tests that score it."""
    parcels = {}
    for n in PUGLIA:
        view = read_top_view(os.path.join(real_data, f"olive_puglia_{n}.tif"))
        h, w = view.bgr.shape[:2]
        polygons = yolo_polygons(os.path.join(real_data, "olive_puglia_labels", f"olive_puglia_{n}.txt"), w, h)
        parcels[n] = (view, polygons, _core.extract_canopies(view.bgr, view.resolution, valid=view.valid).trees)
    return parcels


def puglia_scores(real_data):
    """Each parcel's score against its labels, and against them moved onto the image's edges."""
    scores, registered = {}, {}
    for n, (view, polygons, trees) in puglia_parcels(real_data).items():
        scores[n] = score_trees(trees, polygons, view.resolution)
        registered[n] = score_trees(trees, moved_onto_edges(view.bgr, polygons), view.resolution)
    return scores, registered


def geosam_score(real_data, mode="auto", registered=False):
    """geosam2's score against its labels, and (with `registered`, else None) against them moved
    onto the image's edges, from one extraction."""
    view = read_top_view(os.path.join(real_data, "geosam2_google_small_orchard.tif"))
    h, w = view.bgr.shape[:2]
    polygons = label_studio_polygons(os.path.join(real_data, "geosam2_google_small_orchard_ground_truth.json"), w, h)
    trees = _core.extract_canopies(view.bgr, view.resolution, mode=mode, valid=view.valid).trees

    def score(labels):   # only the inner trees are annotated: inside the labelled crowns' box
        return score_trees(trees, labels, view.resolution, inside=polygon_bounds(labels))
    return score(polygons), (score(moved_onto_edges(view.bgr, polygons)) if registered else None)


def test_the_olive_groves_trees_are_found(real_data, record_property):
    scores, registered = puglia_scores(real_data)
    total = total_score(scores.values())
    for n, s in scores.items():
        print(f"olive_puglia_{n}: {s}")
        record_property(f"puglia_{n}_f1", round(s.f1, 3))
    print(f"Puglia, all seven parcels: {total}")
    record_property("puglia_f1", round(total.f1, 3))
    print(f"Puglia, labels moved onto the image's edges (label_offset): {total_score(registered.values())}")
    assert total.f1 >= 0.85, str(total)
    assert min(s.f1 for s in scores.values()) >= 0.75, {n: round(s.f1, 3) for n, s in scores.items()}


def test_the_same_parcels_at_a_coarser_resolution_give_the_same_trees(real_data):
    """A user's orthophoto may be 0.3 m/px where these are 0.2: the parcels averaged down to 0.3
    m/px (labels scaled alike) score as they do at their own resolution. Segmented at the
    image's own pixels, they lost 0.022 of F1 (0.878 -> 0.856): blurs, opening and seeds one to
    three pixels wide, rounded. Every image is now segmented at about working_resolution_m."""
    native, coarse = [], []
    for view, polygons, trees in puglia_parcels(real_data).values():
        native.append(score_trees(trees, polygons, view.resolution))
        f = view.resolution / 0.3
        bgr = cv2.resize(view.bgr, None, fx=f, fy=f, interpolation=cv2.INTER_AREA)
        valid = cv2.resize(view.valid, (bgr.shape[1], bgr.shape[0]), interpolation=cv2.INTER_NEAREST)
        res = view.resolution * view.bgr.shape[1] / bgr.shape[1]
        found = _core.extract_canopies(bgr, res, valid=valid).trees
        coarse.append(score_trees(found, [p * bgr.shape[1] / view.bgr.shape[1] for p in polygons], res))
    native, coarse = total_score(native), total_score(coarse)
    print(f"Puglia at 0.2 m/px: {native}; averaged down to 0.3 m/px: {coarse}")
    assert abs(coarse.f1 - native.f1) <= 0.01, (str(native), str(coarse))


def test_crowns_cut_by_the_parcels_edge_are_trees_when_half_of_them_shows(real_data):
    """The labelled crowns within 3 m of a parcel's no-data edge: found as a tree unless the edge
    leaves less than half a crown (border_fraction). Until the relief outside the valid area was
    masked, its extrapolation there hid such crowns: recall 0.597 of these 159, 0.654 after, 0.635
    segmented at the working resolution (the parcels' F1 0.878 -> 0.890), 0.667 with crown_reach 1."""
    scores = []
    for view, polygons, trees in puglia_parcels(real_data).values():
        h, w = view.bgr.shape[:2]
        to_edge = cv2.distanceTransform((view.valid > 0).astype(np.uint8), cv2.DIST_L2, 5) * view.resolution
        centres = [np.clip(np.round(polygon_centroid(p)).astype(int), 0, [w - 1, h - 1]) for p in polygons]
        at_edge = [p for p, (x, y) in zip(polygons, centres) if to_edge[y, x] < 3.0]
        scores.append(score_trees(trees, at_edge, view.resolution))
    total = total_score(scores)
    print(f"Puglia, labelled crowns within 3 m of the no-data edge: recall {total.recall:.3f} of {total.truths}")
    assert total.recall >= 0.63, str(total)


def test_another_flights_light_finds_the_same_trees_with_the_maps_soil_hue_decision(real_data):
    # Parcel 59: grey crowns on bright, grey soil. A warmer, darker flight makes the image
    # colourful, the soil-hue rule would turn on and cut the crowns (warm-cast grey) into pieces;
    # with the map image's decision the relit image's trees are the map's.
    view = read_top_view(os.path.join(real_data, "olive_puglia_59.tif"))
    h, w = view.bgr.shape[:2]
    polygons = yolo_polygons(os.path.join(real_data, "olive_puglia_labels", "olive_puglia_59.txt"), w, h)
    map_ex = _core.extract_canopies(view.bgr, view.resolution, valid=view.valid)
    relit = other_light(view.bgr, view.valid)
    own = _core.extract_canopies(relit, view.resolution, valid=view.valid)
    carried = _core.extract_canopies(relit, view.resolution, valid=view.valid,
                                     soil_hue="on" if map_ex.soil_hue_used else "off")
    scores = {name: score_trees(r.trees, polygons, view.resolution) for name, r in
              (("map", map_ex), ("relit, own decision", own), ("relit, the map's", carried))}
    print({name: round(s.f1, 3) for name, s in scores.items()})
    assert not map_ex.soil_hue_used and own.soil_hue_used  # the light moved the decision
    assert scores["relit, the map's"].f1 >= 0.95, scores
    assert abs(len(carried.canopies) - len(map_ex.canopies)) <= 0.05 * len(map_ex.canopies)


@pytest.mark.parametrize("image", [f"olive_puglia_{n}" for n in PUGLIA] + ["geosam2_google_small_orchard"])
def test_another_flights_light_gives_the_maps_canopy_area(real_data, image):
    # The real-image experiments' other-light twins, extracted as the map image was: canopy IoU
    # with the map's over the whole image.
    view = read_top_view(os.path.join(real_data, f"{image}.tif"))
    map_ex = _core.extract_canopies(view.bgr, view.resolution, valid=view.valid)
    relit = align(view.bgr, other_light(view.bgr, view.valid), view.valid, "none")
    later, calibration = extract_like_map(map_ex, view.bgr, relit, view.resolution)
    print(image, calibration)
    assert mask_iou(map_ex.mask, later.mask) >= 0.93, str(calibration)


def test_auto_mode_detects_the_trees_of_a_grassed_orchard(real_data, record_property):
    auto, auto_registered = geosam_score(real_data, "auto", registered=True)
    paper, _ = geosam_score(real_data, "paper")
    print(f"geosam2 small orchard, tree detection: auto {auto}; paper {paper}; auto against the labels moved "
          f"onto the image's edges (label_offset): {auto_registered}")
    for name, s in (("auto", auto), ("paper", paper)):
        record_property(f"geosam_{name}_f1", round(s.f1, 3))
    # grass strips: what holds it is the working resolution, the shade a tree needs, and a tree
    # ending one crown radius from its seed (the strip beside a crown does not pull its centroid)
    assert auto.f1 >= 0.95, str(auto)
    assert auto_registered.f1 >= 0.95, str(auto_registered)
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
            mask = _core.extract_canopies(img, gt["resolution"], mode=mode).mask
            scores[mode].append(mask_iou(mask, truth))
    print(f"synthetic {cover}: IoU paper {np.round(scores['paper'], 3)}, auto {np.round(scores['auto'], 3)}")
    record_property(f"synthetic_{cover}_iou", {m: [round(x, 3) for x in v] for m, v in scores.items()})
    if cover == "soil":
        assert min(scores["auto"]) >= 0.9 and min(scores["paper"]) >= 0.9
    else:
        assert np.mean(scores["auto"]) > np.mean(scores["paper"]) + 0.05


def test_the_synthetic_orchards_trees_are_found(default_orchard):
    # every tree, the young ones among the old included, by the rule real parcels are scored with
    folder, gt = default_orchard
    world = np.array([[t["x"], t["y"], 1.0] for t in gt["trees"]])
    for snap in gt["snapshots"]:
        image = cv2.imread(os.path.join(folder, snap["image"]))
        h, w = image.shape[:2]
        truth = world @ np.array(snap["world_to_pixel"]).T
        truth = truth[(truth[:, 0] >= 0) & (truth[:, 0] < w) & (truth[:, 1] >= 0) & (truth[:, 1] < h)]
        result = _core.extract_canopies(image, gt["resolution"])
        n, _ = cv2.connectedComponents(result.trees, connectivity=8)
        assert n - 1 == len(result.canopies)
        score = match_detections(mask_components(result.trees) * gt["resolution"], truth * gt["resolution"], 1.5)
        assert score.recall >= 0.97 and score.f1 >= 0.95, (snap["image"], str(score))


def test_scale_calibration_on_a_real_canopy_map(real_data):
    # The CearLab map's YAML says 0.0125 m/px, a placeholder; the orchard's spacing (7.1 m rows,
    # 5.9 m trees) implies "roughly 0.05 m/px" (shared/data/README.md). Measured by hand on the
    # map: tree lines about 122 px apart, trees about 96 px apart in a line -> 0.058-0.061.
    from canopy_mcl.perception.calibration import calibrate_scale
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


def test_geotiff_scale_and_valid_area_are_read_from_the_file(real_data):
    view = read_top_view(os.path.join(real_data, "olive_puglia_229.tif"))
    assert abs(view.resolution - 0.20) < 1e-6 and "UTM zone 33N" in view.scale_source
    assert view.valid is not None and 0.2 < (view.valid == 0).mean() < 0.5, "white outside the parcel is nodata"
    geosam = read_top_view(os.path.join(real_data, "geosam2_google_small_orchard.tif"))
    # EPSG:3857, 0.298 units at latitude 38.5: 0.298 * cos(38.5 deg) on the ground
    assert abs(geosam.resolution - 0.2337) < 0.001 and "Pseudo-Mercator" in geosam.scale_source


def test_olive_grove_map_counts_its_trees(real_data, tmp_path):
    # The count to match is made by other means: the planting lattice from the image's
    # autocorrelation (no segmentation), parcel area / area per tree.
    from canopy_mcl.perception.evaluation import lattice_tree_count
    from canopy_mcl.perception.drawing import draw_map_preview
    img = cv2.imread(os.path.join(real_data, "olive_puglia_229.tif"))
    lattice, cell_m2, (v1, v2) = lattice_tree_count(img, 0.20)
    result = _core.extract_canopies(img, 0.20)
    built = _core.build_canopy_map(result.mask, 0.20, str(tmp_path / "olive"))
    picture = os.path.join(os.environ.get("CANOPY_MCL_TEST_OUTPUT", str(tmp_path)), "olive_puglia_229_map.png")
    os.makedirs(os.path.dirname(picture), exist_ok=True)
    cv2.imwrite(picture, draw_map_preview(img, built["image"]))
    print(f"olive grove: {len(result.canopies)} trees, {built['canopies']} outlines in the map; lattice "
          f"count {lattice:.0f} (cell {cell_m2:.1f} m^2, vectors {np.round(v1, 2)} m, {np.round(v2, 2)} m); "
          f"picture {picture}")
    assert abs(len(result.canopies) - lattice) <= 0.1 * lattice


def test_the_soil_hue_rule_keeps_shadows_on_bare_soil_out_and_can_be_set(default_orchard):
    # The synthetic orchard's bare soil is brown: shadows on it keep its hue, and the vegetation
    # index, darker there, ranks them near the crowns. Its colour turns the rule on; set off, the
    # shadows join the crowns.
    folder, gt = default_orchard
    snap = gt["snapshots"][0]
    img = cv2.imread(os.path.join(folder, snap["image"]))
    truth = cv2.imread(os.path.join(folder, snap["canopy_mask"]), cv2.IMREAD_GRAYSCALE)
    runs = {rule: _core.extract_canopies(img, gt["resolution"], soil_hue=rule) for rule in ("auto", "on", "off")}
    iou = {rule: mask_iou(r.mask, truth) for rule, r in runs.items()}
    print(f"synthetic bare soil, soil-hue rule auto/on/off: IoU {iou}")
    assert runs["auto"].soil_hue_used and runs["on"].soil_hue_used and not runs["off"].soil_hue_used
    assert np.array_equal(runs["auto"].mask, runs["on"].mask)
    assert iou["auto"] >= 0.9 and iou["off"] < 0.8, iou
    with pytest.raises(ValueError, match="soil-hue rule 'sometimes'"):
        _core.extract_canopies(img, gt["resolution"], soil_hue="sometimes")
