"""Registration of a tracking snapshot to the map snapshot (automatic; the original did it by hand)."""
import os

import cv2
import numpy as np
import pytest

from canopy_mcl.perception.evaluation import transform_offsets
from canopy_mcl.perception.registration import RegistrationError, register


def test_snapshots_register_to_the_first_within_a_pixel(default_orchard):
    folder, gt = default_orchard
    first = cv2.imread(os.path.join(folder, gt["snapshots"][0]["image"]))
    for snap in gt["snapshots"][1:]:
        reg = register(first, cv2.imread(os.path.join(folder, snap["image"])))
        err = transform_offsets(reg.transform, snap["to_first"], snap["trunks_px"])
        print(f"{snap['name']} ({snap['season']}): {reg.inliers} inliers, residual "
              f"{reg.residual_px:.2f} px, trunks off by {err.mean():.2f} px on average")
        assert err.max() < 1.0, snap["name"]


def test_unrelated_images_do_not_register(default_orchard, tmp_path):
    folder, gt = default_orchard
    first = cv2.imread(os.path.join(folder, gt["snapshots"][0]["image"]))
    rng = np.random.default_rng(0)
    noise = cv2.GaussianBlur(rng.integers(0, 255, (1500, 1500, 3), dtype=np.uint8), (0, 0), 2)
    with pytest.raises(RegistrationError, match="register|matches|features"):
        register(first, noise)
    with pytest.raises(RegistrationError, match="features"):
        register(first, np.full((500, 500, 3), 128, np.uint8))


def test_a_pair_the_approximate_index_cannot_match_registers_by_brute_force(default_orchard, monkeypatch):
    from canopy_mcl.perception import registration

    class NoMatches:   # an index that finds nothing, as LSH may on a hard pair
        def knnMatch(self, query, train, k):
            return []
    monkeypatch.setattr(registration, "_lsh_matcher", NoMatches)
    folder, gt = default_orchard
    first = cv2.imread(os.path.join(folder, gt["snapshots"][0]["image"]))
    snap = gt["snapshots"][1]
    reg = register(first, cv2.imread(os.path.join(folder, snap["image"])))
    assert transform_offsets(reg.transform, snap["to_first"], snap["trunks_px"]).max() < 1.0


@pytest.mark.parametrize("image", ["olive_puglia_27", "geosam2_google_small_orchard"])
def test_a_real_image_under_other_light_rotated_and_shifted_registers_within_a_pixel(real_data, image):
    # A dense parcel (735 crowns) and a small grassy one; the LSH index's matches suffice on both.
    from canopy_mcl.perception.evaluation import other_light
    from canopy_mcl.perception.imagery import read_top_view
    view = read_top_view(os.path.join(real_data, image + ".tif"))
    h, w = view.bgr.shape[:2]
    moved_by = cv2.getRotationMatrix2D((w / 2, h / 2), 3.0, 1.0)
    moved_by[:, 2] += (25, -15)
    tracking = cv2.warpAffine(other_light(view.bgr, view.valid), moved_by, (w, h))
    reg = register(view.bgr, tracking)
    back = cv2.invertAffineTransform(moved_by)
    corners = np.array([[0, 0], [w, 0], [0, h], [w, h]], float)
    error = np.abs(corners @ reg.transform[:, :2].T + reg.transform[:, 2] - (corners @ back[:, :2].T + back[:, 2]))
    assert error.max() < 1.0, (reg.inliers, reg.matches, error.max())
