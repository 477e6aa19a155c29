"""The tree-detection scoring rule and the label check, on made-up crowns (no real data needed)."""
import cv2
import numpy as np

from canopy_mcl.perception.evaluation import label_offset, match_detections, score_trees


def crowns_image(centres, radius=9, size=(160, 200)):
    """Dark discs on bright soil, and each disc's outline as a 32-point polygon."""
    img = np.full(size + (3,), 180, np.uint8)
    polygons = []
    a = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    for x, y in centres:
        cv2.circle(img, (x, y), radius, (40, 70, 50), -1, lineType=cv2.LINE_AA)
        polygons.append(np.c_[x + radius * np.cos(a), y + radius * np.sin(a)])
    return img, polygons


CENTRES = [(30 + 35 * i, 30 + 33 * j) for i in range(5) for j in range(4)]


def test_nearest_pairs_are_matched_first_and_each_crown_once():
    truth = [[0, 0], [2.5, 0]]
    # Taken in detection order, the one at 1.2 would take the crown at 0 (1.2 < 1.3) and leave
    # the one at 0.3 nothing within 1.5; nearest pairs first, both match.
    assert match_detections([[1.2, 0], [0.3, 0]], truth, 1.5).true_positives == 2
    s = match_detections([[0.2, 0], [0.1, 0], [30, 0]], [[0, 0]], 1.5)   # one crown, matched once
    assert (s.true_positives, s.detections, s.truths) == (1, 3, 1)
    assert abs(s.f1 - 2 * (1 / 3) * 1 / (1 / 3 + 1)) < 1e-12


def test_trees_are_scored_by_their_components_centroids_in_metres():
    img, polygons = crowns_image(CENTRES)
    mask = np.zeros(img.shape[:2], np.uint8)
    for x, y in CENTRES:
        cv2.circle(mask, (x + 4, y), 8, 255, -1)   # 4 px off: 0.8 m at 0.2 m/px, within 1.5 m
    assert score_trees(mask, polygons, 0.2).f1 == 1.0
    assert score_trees(mask, polygons, 0.5).f1 == 0.0   # 2 m off at 0.5 m/px


def test_label_offset_finds_how_far_the_labels_are_off_the_crowns():
    img, polygons = crowns_image(CENTRES)
    assert label_offset(img, polygons) == (0.0, 0.0)
    moved = [p + [2.5, -1.5] for p in polygons]   # labels drawn 2.5 px right, 1.5 px up
    dx, dy = label_offset(img, moved)
    assert abs(dx + 2.5) <= 0.5 and abs(dy - 1.5) <= 0.5, (dx, dy)
