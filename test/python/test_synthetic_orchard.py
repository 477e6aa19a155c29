"""The synthetic orchard: the project's default data set and its ground truth."""
import hashlib
import os

import cv2
import numpy as np
import pytest

from canopy_mcl import _core
from canopy_mcl.synthetic import (DatasetRequest, OrchardSpec, Vehicle, load_ground_truth,
                                  make_conditions, make_orchard, sun_position, write_dataset)


def _digest(folder):
    h = hashlib.sha256()
    for name in sorted(os.listdir(folder)):
        with open(os.path.join(folder, name), "rb") as f:
            h.update(name.encode() + f.read())
    return h.hexdigest()


def _paper_iou(folder, snap, resolution):
    img = cv2.imread(os.path.join(folder, snap["image"]))
    truth = cv2.imread(os.path.join(folder, snap["canopy_mask"]), cv2.IMREAD_GRAYSCALE) > 0
    # the paper's HSV band and area threshold
    mask = _core.extract_canopies(img, resolution, mode="paper").mask > 0
    return (mask & truth).sum() / float((mask | truth).sum())


def test_paper_extraction_matches_ground_truth_on_bare_soil(default_orchard):
    folder, gt = default_orchard
    ious = [_paper_iou(folder, s, gt["resolution"]) for s in gt["snapshots"]]
    print("bare soil IoU per snapshot:", ", ".join(f"{i:.3f}" for i in ious))
    assert min(ious) >= 0.9, ious


def test_paper_extraction_fails_on_grass_cover(grass_orchard):
    # The reason the next issue adds an adaptive mode: a fixed green band joins grass and trees.
    folder, gt = grass_orchard
    ious = [_paper_iou(folder, s, gt["resolution"]) for s in gt["snapshots"]]
    print("grass cover IoU per snapshot:", ", ".join(f"{i:.3f}" for i in ious))
    assert max(ious) < 0.6, ious


def test_same_seed_same_bytes_other_seed_other_orchard(tmp_path):
    spec = OrchardSpec(rows=2, trees_per_row=3, headland=3.0)
    paths = []
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        write_dataset(DatasetRequest(out_dir=str(tmp_path / name), seed=seed, snapshots=2,
                                     resolution=0.05, spec=spec), progress=lambda s: None)
        paths.append(str(tmp_path / name))
    assert _digest(paths[0]) == _digest(paths[1])
    assert _digest(paths[0]) != _digest(paths[2])


def test_ground_truth_describes_the_images(default_orchard):
    folder, gt = default_orchard
    assert load_ground_truth(folder)["seed"] == 1
    assert gt["resolution"] == pytest.approx(0.026)
    w_m, h_m = gt["extent_m"]
    assert len(gt["snapshots"]) == 4
    spec = gt["orchard"]
    assert 6 <= spec["rows"] <= 10 and 8 <= spec["trees_per_row"] <= 15
    assert spec["row_spacing"] == pytest.approx(7.1) and spec["tree_spacing"] == pytest.approx(5.9)
    assert len(gt["trees"]) == spec["trees"] == spec["rows"] * spec["trees_per_row"] - len(spec["missing"])
    assert spec["missing"], "the default orchard has some missing trees"
    for snap in gt["snapshots"]:
        img = cv2.imread(os.path.join(folder, snap["image"]))
        mask = cv2.imread(os.path.join(folder, snap["canopy_mask"]), cv2.IMREAD_GRAYSCALE)
        assert img.shape[1::-1] == tuple(snap["size_px"]) == mask.shape[::-1]
        assert set(np.unique(mask)) <= {0, 255}
        # every mature trunk stands under canopy in the mask of every snapshot
        for tree, (u, v) in zip(gt["trees"], snap["trunks_px"]):
            if not tree["young"]:
                assert mask[int(v), int(u)] == 255, (snap["name"], tree["label"])
    # trunks in metres and in pixels of the first snapshot agree (map_server frame: y up,
    # origin at the bottom-left corner)
    first = gt["snapshots"][0]
    height_px = first["size_px"][1]
    for tree, (u, v) in zip(gt["trees"], first["trunks_px"]):
        assert u * gt["resolution"] == pytest.approx(tree["x"], abs=1e-3)
        assert (height_px - v) * gt["resolution"] == pytest.approx(tree["y"], abs=1e-3)


def test_to_first_maps_trunks_between_snapshots(default_orchard):
    _, gt = default_orchard
    first = np.array(gt["snapshots"][0]["trunks_px"])
    for snap in gt["snapshots"][1:]:
        a = np.array(snap["to_first"])
        mapped = np.array(snap["trunks_px"]) @ a[:, :2].T + a[:, 2]
        assert np.abs(mapped - first).max() < 1e-3
        # and the misregistration is real: a few pixels at least, a few metres at most
        shift = np.linalg.norm(np.array(snap["trunks_px"]) - first, axis=1)
        assert 2.0 < shift.mean() < 4.0 / gt["resolution"], snap["name"]


def test_crown_shift_is_how_far_a_flights_crowns_lean_from_the_trunks(default_orchard):
    # bench/investigations/crown_frame_error.py reads it: the scene's share of a canopy map's error
    folder, gt = default_orchard
    snaps = gt["snapshots"]
    assert snaps[0]["crown_shift_m"] == [0.0, 0.0]

    def crown_centroids(mask):   # of the crown over each trunk, in the first snapshot's pixels
        _, labels, _, centroids = cv2.connectedComponentsWithStats(mask.astype(np.uint8))
        at = [labels[int(v), int(u)] for u, v in snaps[0]["trunks_px"]]
        return np.array([centroids[k] if k else (np.nan, np.nan) for k in at])

    ref = crown_centroids(cv2.imread(os.path.join(folder, snaps[0]["canopy_mask"]), cv2.IMREAD_GRAYSCALE) > 0)
    w, h = snaps[0]["size_px"]
    for s in snaps[1:]:
        m = cv2.imread(os.path.join(folder, s["canopy_mask"]), cv2.IMREAD_GRAYSCALE)
        warped = cv2.warpAffine(m, np.array(s["to_first"]), (w, h), flags=cv2.INTER_NEAREST) > 0
        lean = np.nanmedian(crown_centroids(warped) - ref, axis=0) * gt["resolution"] * np.array([1, -1])  # y up
        assert np.hypot(*s["crown_shift_m"]) > 0.01, s["name"]
        assert lean == pytest.approx(s["crown_shift_m"], abs=0.01), s["name"]


def test_snapshots_differ_in_light_season_and_canopy_shape(default_orchard):
    folder, gt = default_orchard
    snaps = gt["snapshots"]
    assert {s["season"] for s in snaps} == {"spring", "autumn"}
    assert len({round(s["sun_azimuth_deg"]) for s in snaps}) == len(snaps)
    # canopy masks, brought into the first snapshot's frame, overlap strongly but not exactly
    ref = cv2.imread(os.path.join(folder, snaps[0]["canopy_mask"]), cv2.IMREAD_GRAYSCALE) > 0
    hues = []
    for s in snaps:
        img = cv2.imread(os.path.join(folder, s["image"]))
        m = cv2.imread(os.path.join(folder, s["canopy_mask"]), cv2.IMREAD_GRAYSCALE)
        hues.append(np.median(cv2.cvtColor(img, cv2.COLOR_BGR2HSV)[..., 0][m > 0]))
        if s is snaps[0]:
            continue
        w, h = snaps[0]["size_px"]
        warped = cv2.warpAffine(m, np.array(s["to_first"]), (w, h), flags=cv2.INTER_NEAREST) > 0
        iou = (warped & ref).sum() / float((warped | ref).sum())
        assert 0.75 < iou < 0.995, (s["name"], iou)
    autumn = [h for h, s in zip(hues, snaps) if s["season"] == "autumn"]
    spring = [h for h, s in zip(hues, snaps) if s["season"] == "spring"]
    assert max(autumn) < min(spring), "autumn foliage is yellower (lower hue) than spring"


def test_every_canopy_outline_is_its_own():
    orchard = make_orchard(OrchardSpec(), seed=3)
    mature = [t for t in orchard.trees if not t.young]
    shapes = np.array([t.harmonics for t in mature])
    d = np.linalg.norm(shapes[:, None, :] - shapes[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    assert d.min() > 0.02  # no two crowns share an outline


def test_finer_resolution_renders_the_same_orchard(tmp_path):
    spec = OrchardSpec(rows=2, trees_per_row=3, headland=3.0)
    coarse = write_dataset(DatasetRequest(out_dir=str(tmp_path / "c"), seed=2, snapshots=1,
                                          resolution=0.026, spec=spec), progress=lambda s: None)
    fine = write_dataset(DatasetRequest(out_dir=str(tmp_path / "f"), seed=2, snapshots=1,
                                        resolution=0.0157, spec=spec), progress=lambda s: None)
    assert coarse["trees"] == fine["trees"]
    wc, hc = coarse["snapshots"][0]["size_px"]
    wf, hf = fine["snapshots"][0]["size_px"]
    assert wf / wc == pytest.approx(0.026 / 0.0157, rel=0.01)
    mc = cv2.imread(str(tmp_path / "c" / "snapshot_00_canopy_mask.png"), 0)
    mf = cv2.imread(str(tmp_path / "f" / "snapshot_00_canopy_mask.png"), 0)
    canopy_m2 = [np.count_nonzero(m) * r * r for m, r in ((mc, 0.026), (mf, 0.0157))]
    assert canopy_m2[0] == pytest.approx(canopy_m2[1], rel=0.02)


def _orchard_with_vehicle(folder, snapshots):
    """A 2 x 3-tree orchard with the UGV in the middle of the aisle between the two rows."""
    spec = OrchardSpec(rows=2, trees_per_row=3, headland=3.0, row_angle_deg=0.0, missing_rate=0.0)
    x, y = make_orchard(spec, seed=4).nominal_position(0.5, 1.0)
    return write_dataset(DatasetRequest(out_dir=str(folder), seed=4, snapshots=snapshots,
                                        resolution=0.02, spec=spec,
                                        vehicle=Vehicle(float(x), float(y), 0.3)),
                         progress=lambda s: None)


def test_vehicle_marker_is_drawn_where_the_ground_truth_says(tmp_path):
    gt = _orchard_with_vehicle(tmp_path, snapshots=1)
    snap = gt["snapshots"][0]
    assert snap["vehicle"]["visible_fraction"] == pytest.approx(1.0)
    img = cv2.imread(str(tmp_path / snap["image"]))
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
    # the reference's vehicle band: H 210-230 deg, S and V 60-100 %
    purple = cv2.inRange(hsv, (105, 153, 153), (115, 255, 255))
    ys, xs = np.nonzero(purple)
    assert len(xs) > 100
    u, v = snap["vehicle"]["pixel"]
    assert abs(xs.mean() + 0.5 - u) < 1.5 and abs(ys.mean() + 0.5 - v) < 1.5


def test_sun_follows_the_day():
    az_morning, el_morning = sun_position(4, 9.0)
    az_noon, el_noon = sun_position(4, 12.0)
    az_evening, _ = sun_position(4, 16.0)
    assert 90 < az_morning < 180 and az_noon == pytest.approx(180, abs=1) and 180 < az_evening < 270
    assert el_noon > el_morning
    assert sun_position(11, 12.0)[1] < el_noon  # lower sun in November


def test_bad_requests_are_rejected_with_a_message(tmp_path):
    with pytest.raises(ValueError, match="ground_cover"):
        make_orchard(OrchardSpec(ground_cover="snow"), seed=1)
    with pytest.raises(ValueError, match="at least one row"):
        make_orchard(OrchardSpec(rows=0), seed=1)
    with pytest.raises(ValueError, match="at least one snapshot"):
        make_conditions(0, seed=1)
    with pytest.raises(ValueError, match="image format"):
        write_dataset(DatasetRequest(out_dir=str(tmp_path), image_format="tiff"))


def _solidities(mask, min_area_px):
    contours, _ = cv2.findContours((mask > 0).astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_NONE)
    return [cv2.contourArea(c) / cv2.contourArea(cv2.convexHull(c)) for c in contours
            if cv2.contourArea(c) >= min_area_px]


def test_crowns_are_as_irregular_as_a_real_orchards(real_data, tmp_path):
    # Solidity (area / convex hull area) of the crowns in a real canopy map, against ours
    # rendered at that map's pixel size (about 0.05 m/px, see shared/data/README.md).
    real = cv2.imread(os.path.join(real_data, "cearlab_maps", "map_canopies.pgm"), -1)
    real_solidity = np.median(_solidities(real, 1500))
    gt = write_dataset(DatasetRequest(out_dir=str(tmp_path), seed=1, snapshots=1, resolution=0.05),
                       progress=lambda s: None)
    ours = cv2.imread(str(tmp_path / gt["snapshots"][0]["canopy_mask"]), 0)
    our_solidity = np.median(_solidities(ours, 1500))
    print(f"median crown solidity: real {real_solidity:.3f}, synthetic {our_solidity:.3f}")
    assert abs(our_solidity - real_solidity) < 0.04


def test_scale_calibration_recovers_the_synthetic_resolution(default_orchard):
    from canopy_mcl.perception.calibration import calibrate_scale
    folder, gt = default_orchard
    img = cv2.imread(os.path.join(folder, gt["snapshots"][0]["image"]))
    est = calibrate_scale(img, gt["orchard"]["row_spacing"], gt["orchard"]["tree_spacing"],
                          guess=0.05)
    assert est["metres_per_pixel"] == pytest.approx(gt["resolution"], rel=0.03)


def test_vehicle_detection_finds_the_synthetic_ugv(tmp_path):
    gt = _orchard_with_vehicle(tmp_path, snapshots=2)
    for snap in gt["snapshots"]:
        found = _core.detect_vehicle(cv2.imread(str(tmp_path / snap["image"])))
        assert found is not None, snap["name"]
        u, v = snap["vehicle"]["pixel"]
        assert np.hypot(found[0] + 0.5 - u, found[1] + 0.5 - v) < 2.0  # pixel centres
        # the marker points forward: the vehicle's heading (0.3 rad) is read from it
        assert abs(found[2] - 0.3) < 0.1, snap["name"]
