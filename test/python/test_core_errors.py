"""The C++ core's exceptions reach Python as what they are: ValueError for bad arguments,
RuntimeError for a request that cannot be met, OSError only for files; pybind11's own
conversion errors stay TypeError."""
import numpy as np
import pytest

from canopy_mcl import _core


def walled_cost():
    cost = np.ones((40, 40), np.float32)
    cost[:, 20] = np.inf          # a wall from top to bottom
    return cost


def test_an_unreachable_goal_is_a_runtime_error_not_a_file_error():
    with pytest.raises(RuntimeError, match="no path") as e:
        _core.plan_path(walled_cost(), (5, 5), (35, 5))
    assert not isinstance(e.value, OSError)


def test_a_goal_on_a_wall_is_a_bad_argument():
    with pytest.raises(ValueError):
        _core.plan_path(walled_cost(), (5, 5), (20, 5))


def test_a_file_that_cannot_be_written_is_an_os_error(tmp_path):
    mask = np.zeros((60, 60), np.uint8)
    mask[20:40, 20:40] = 255
    with pytest.raises(OSError, match="cannot write") as e:
        _core.build_canopy_map(mask, 0.05, prefix=str(tmp_path / "no_such_folder" / "map"))
    assert isinstance(e.value, _core.FileError)


def test_pybind11_conversion_errors_are_left_alone():
    with pytest.raises(TypeError):
        _core.build_canopy_map("not an image", 0.05)


def test_an_extraction_option_out_of_its_range_is_refused_by_name():
    img = np.zeros((40, 40, 3), np.uint8)
    with pytest.raises(ValueError, match=r"seed_separation: must be in \(0, inf\), got -1"):
        _core.extract_canopies(img, 0.1, options={"seed_separation": -1})
    with pytest.raises(ValueError, match="extract_canopies: unknown option 'seed_spacing'"):
        _core.extract_canopies(img, 0.1, options={"seed_spacing": 1})


def test_the_extractor_table_lists_the_auto_modes_parameters_with_their_defaults():
    table = {p["name"]: p for p in _core.extractor_parameters()}
    assert table["working_resolution_m"]["default"] == pytest.approx(0.13)
    assert table["working_resolution_m"]["unit"] == "m"
    assert table["chroma_guide_px"]["default"] == 3 and table["chroma_guide_px"]["unit"] == "px"
    assert "mode" not in table and len(table) == 22
