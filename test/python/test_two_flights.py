"""One map from two flights: a later flight's image extracted as the map image was (colours,
soil-hue decision), and extraction that JPEG's colour blocks do not move at coarse pixels."""
import os
import subprocess

import cv2
import numpy as np
import pytest

from canopy_mcl import _core
from canopy_mcl.experiments.scene import prepare_scene
from canopy_mcl.perception.evaluation import mask_iou, other_light
from canopy_mcl.synthetic import DatasetRequest, OrchardSpec, write_dataset

SCRIPTS = os.path.join(os.path.dirname(__file__), "..", "..", "scripts")
COARSE = 0.2   # m/px: the orthophotos' scale, where a JPEG block is 1.6 m of ground


@pytest.fixture(scope="module")
def coarse_orchard(tmp_path_factory):
    """The default orchard at an orthophoto's 0.2 m/px, lossless."""
    out = tmp_path_factory.mktemp("coarse_orchard")
    gt = write_dataset(DatasetRequest(out_dir=str(out), seed=1, snapshots=1, image_format="png",
                                      spec=OrchardSpec(), resolution=COARSE), progress=lambda _: None)
    return cv2.imread(os.path.join(str(out), gt["snapshots"][0]["image"]))


def jpeg(bgr, quality):
    ok, data = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, quality])
    return cv2.imdecode(data, cv2.IMREAD_COLOR)


def canopy_iou(bgr, other, **options):
    a = _core.extract_canopies(bgr, COARSE, options=options)
    b = _core.extract_canopies(other, COARSE, options=options, soil_hue="on" if a.soil_hue_used else "off")
    return mask_iou(a.mask, b.mask)


def test_jpeg_blocks_do_not_draw_the_canopies_at_coarse_pixels(coarse_orchard):
    guided = canopy_iou(coarse_orchard, jpeg(coarse_orchard, 60))
    plain = canopy_iou(coarse_orchard, jpeg(coarse_orchard, 60), chroma_guide_px=0)
    assert guided >= 0.93 and guided > plain + 0.03, (guided, plain)


def test_a_later_flight_under_other_light_is_read_in_the_map_images_colours(coarse_orchard):
    later = other_light(coarse_orchard, exposure=0.7, warmth=0.12, blur_px=0, jpeg_quality=95)
    scene = {c: prepare_scene(coarse_orchard, later, COARSE, registration="none", colours=c) for c in ("own", "auto")}
    calibration = scene["auto"].registration["calibration"]
    assert calibration["colours_matched"] and calibration["iou_matched"] > calibration["iou_own"], calibration
    own = scene["own"].registration["calibration"]
    assert not own["colours_matched"] and np.isnan(own["iou_matched"])
    m = scene["auto"].canopy_mask
    assert mask_iou(m, scene["auto"].scan_masks["canopies"]) > mask_iou(m, scene["own"].scan_masks["canopies"])


def test_a_change_of_season_keeps_the_images_own_colours(default_orchard):
    # autumn's yellowing crowns over the same soil are no change of light: curves fitted to them
    # would move soil and crowns alike
    folder, gt = default_orchard
    snaps = {s["season"]: s for s in gt["snapshots"][1:]}
    map_bgr = cv2.imread(os.path.join(folder, gt["snapshots"][0]["image"]))
    autumn = cv2.imread(os.path.join(folder, snaps["autumn"]["image"]))
    calibration = prepare_scene(map_bgr, autumn, gt["resolution"]).registration["calibration"]
    assert not calibration["colours_matched"] and calibration["iou_own"] > calibration["iou_matched"], calibration


def tool(*args):
    return subprocess.run(["/usr/bin/python3", os.path.join(SCRIPTS, "extract_canopies"), *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def test_extract_canopies_with_a_reference_writes_on_the_maps_pixels(coarse_orchard, tmp_path):
    cv2.imwrite(str(tmp_path / "map.png"), coarse_orchard)
    later = other_light(coarse_orchard)[10:-10, 20:]   # cropped: another footprint, registered
    cv2.imwrite(str(tmp_path / "later.png"), later)
    p = tool(tmp_path / "later.png", "--reference", tmp_path / "map.png", "--resolution", COARSE,
             "--canopy-area", "--out", tmp_path / "mask.png")
    assert p.returncode == 0, p.stderr
    assert "registered" in p.stdout and "canopy IoU with the map" in p.stdout, p.stdout
    mask = cv2.imread(str(tmp_path / "mask.png"), cv2.IMREAD_GRAYSCALE)
    assert mask.shape == coarse_orchard.shape[:2]
    assert mask_iou(mask, _core.extract_canopies(coarse_orchard, COARSE).mask) > 0.8


@pytest.mark.parametrize("extra, says", [(["--registration", "none"], "same size"),
                                         (["--mode", "paper"], "drop --mode paper")])
def test_extract_canopies_refuses_what_it_cannot_calibrate(coarse_orchard, tmp_path, extra, says):
    cv2.imwrite(str(tmp_path / "map.png"), coarse_orchard)
    cv2.imwrite(str(tmp_path / "later.png"), coarse_orchard[:, 40:])
    p = tool(tmp_path / "later.png", "--reference", tmp_path / "map.png", "--resolution", COARSE,
             "--out", tmp_path / "mask.png", *extra)
    assert p.returncode == 2 and says in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert not (tmp_path / "mask.png").exists()


def test_the_calibration_for_the_live_path_is_written_whole(coarse_orchard, tmp_path):
    import yaml
    cv2.imwrite(str(tmp_path / "map.png"), coarse_orchard)
    later = other_light(coarse_orchard, exposure=0.7, warmth=0.12, blur_px=0, jpeg_quality=95)
    cv2.imwrite(str(tmp_path / "later.png"), later)
    p = tool(tmp_path / "later.png", "--reference", tmp_path / "map.png", "--resolution", COARSE,
             "--registration", "none", "--out", tmp_path / "mask.png", "--calibration-out", tmp_path / "c.yaml")
    assert p.returncode == 0, p.stderr
    doc = yaml.safe_load((tmp_path / "c.yaml").read_text())
    assert doc["format"] == "canopy_mcl/colour_calibration" and doc["colours_matched"]
    curves = np.array([doc["curves"][c] for c in ("blue", "green", "red")], np.uint8)
    assert curves.shape == (3, 256) and (np.diff(curves.astype(int), axis=1) >= 0).all()
    restored = _core.apply_colour_curves(later, curves)
    assert np.abs(restored.astype(int) - coarse_orchard).mean() < np.abs(later.astype(int) - coarse_orchard).mean() / 4


def test_a_calibration_needs_a_reference(coarse_orchard, tmp_path):
    cv2.imwrite(str(tmp_path / "later.png"), coarse_orchard)
    p = tool(tmp_path / "later.png", "--resolution", COARSE, "--out", tmp_path / "mask.png",
             "--calibration-out", tmp_path / "c.yaml")
    assert p.returncode == 2 and "needs --reference" in p.stderr, p.stderr
    assert not (tmp_path / "mask.png").exists() and not (tmp_path / "c.yaml").exists()
