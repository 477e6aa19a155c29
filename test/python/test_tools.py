"""The command-line tools: what they write, what they print, how they fail."""
import os
import subprocess

import cv2
import numpy as np
import yaml

from canopy_mcl import _core

SCRIPTS = os.path.join(os.path.dirname(__file__), "..", "..", "scripts")


def tool(name, *args):
    return subprocess.run(["/usr/bin/python3", os.path.join(SCRIPTS, name), *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def test_build_canopy_map_writes_a_map_server_map(default_orchard, tmp_path):
    folder, gt = default_orchard
    image = os.path.join(folder, gt["snapshots"][0]["image"])
    p = tool("build_canopy_map", image, "--resolution", gt["resolution"], "--out", tmp_path / "m")
    assert p.returncode == 0, p.stderr
    assert "canopies" in p.stdout
    meta = yaml.safe_load((tmp_path / "m.yaml").read_text())
    assert meta["resolution"] == gt["resolution"] and meta["negate"] == 1
    pgm = cv2.imread(str(tmp_path / meta["image"]), cv2.IMREAD_UNCHANGED)
    assert pgm.shape[::-1] == tuple(gt["snapshots"][0]["size_px"])
    assert set(np.unique(pgm)) == {0, 128, 255}
    assert (tmp_path / "m_preview.png").exists()
    count = int(p.stdout.split()[0])
    assert 0.8 * gt["orchard"]["trees"] <= count <= gt["orchard"]["trees"]


def test_extract_canopies_writes_the_trees_or_the_canopy_area(default_orchard, tmp_path):
    folder, gt = default_orchard
    image = os.path.join(folder, gt["snapshots"][0]["image"])
    same = _core.extract_canopies(cv2.imread(image), gt["resolution"])  # the tool is the core, nothing else
    for flag, key in (((), "trees"), (("--canopy-area",), "mask")):
        p = tool("extract_canopies", image, "--out", tmp_path / "mask.png", "--resolution", gt["resolution"], *flag)
        assert p.returncode == 0, p.stderr
        mask = cv2.imread(str(tmp_path / "mask.png"), cv2.IMREAD_GRAYSCALE)
        np.testing.assert_array_equal(mask, getattr(same, key))
    n, _ = cv2.connectedComponents(same.trees, connectivity=8)
    assert n - 1 == len(same.canopies) == int(p.stdout.split()[0]), "one component per tree"


def test_tools_fail_with_a_message_and_a_non_zero_status(tmp_path):
    soil = tmp_path / "soil.png"
    cv2.imwrite(str(soil), np.full((60, 60, 3), (70, 95, 135), np.uint8))
    text = tmp_path / "notes.txt"
    text.write_text("not an image")
    cases = [
        (("extract_canopies", tmp_path / "missing.png", "--out", tmp_path / "o.png"), "no such file"),
        (("extract_canopies", text, "--out", tmp_path / "o.png"), "not a readable image"),
        (("build_canopy_map", soil, "--resolution", "0", "--out", tmp_path / "m"), "--resolution"),
        (("build_canopy_map", soil, "--resolution", "nan", "--out", tmp_path / "m"), "--resolution"),
        (("build_canopy_map", soil, "--resolution", "0.05", "--out", tmp_path / "m"), "no canopies found in its valid area of 9 m^2"),
        (("extract_canopies", soil, "--resolution", "0.05", "--out", tmp_path / "o.png"), "no canopies found"),
        (("extract_canopies", soil, "--out", tmp_path / "o.png"), "carries no ground scale"),
        (("extract_canopies", soil, "--resolution", "0.05", "--out", soil), "is the input image"),
        (("extract_canopies", soil, "--resolution", "0.05", "--out", tmp_path / "mask.xyz"), "unknown image extension"),
    ]
    for args, message in cases:
        p = tool(*args)
        assert p.returncode != 0, args
        assert message in p.stderr, (args, p.stderr)
        assert "Traceback" not in p.stderr
    assert not (tmp_path / "m.yaml").exists(), "nothing half-written"
    assert not (tmp_path / "o.png").exists()
    assert cv2.imread(str(soil)) is not None, "the input is untouched"
