"""The shipped configuration and its documentation agree with the code that reads them."""
import math
import os

import pytest
import yaml

from canopy_mcl.localization import parameters

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
CONFIG = os.path.join(ROOT, "config")
DOCS = os.path.join(ROOT, "docs", "parameters.md")


def load(name):
    with open(os.path.join(CONFIG, name)) as f:
        return yaml.safe_load(f)


def test_the_nodelet_yaml_holds_every_localizer_parameter_at_its_default():
    # config/localization.yaml feeds the LocalizationNodelet (live and rosbag paths); the table's
    # defaults the offline runner: an experiment must not change with the path.
    nodelet = load("localization.yaml")
    for p in parameters.table():
        assert p["name"] in nodelet, f"config/localization.yaml lacks {p['name']}"
        value, default = nodelet[p["name"]], p["default"]
        if isinstance(default, str):
            assert value == default, p["name"]
        else:
            assert math.isclose(value, default, rel_tol=1e-9), (p["name"], value, default)
    parameters.check({k: v for k, v in nodelet.items() if k in parameters.defaults()})


def test_the_generated_parameter_table_in_the_docs_is_current():
    with open(DOCS) as f:
        text = f.read()
    assert parameters.replace_section(text) == text, "docs/parameters.md is out of date: run make docs"


@pytest.mark.parametrize("name", ["localization.yaml", "perception.yaml", "canopy_extraction.yaml"])
def test_every_shipped_parameter_is_documented(name):
    with open(DOCS) as f:
        docs = f.read()
    for key in load(name):
        assert f"`{key}`" in docs or f"`{key.rsplit('_', 1)[0]}_" in docs, \
            f"config/{name}: {key} is not in docs/parameters.md"


@pytest.mark.parametrize("name", parameters.HEADINGS)
def test_the_launch_files_heading_ranges_are_the_packages(name):
    shipped = load(f"heading_{name}.yaml")
    assert shipped == pytest.approx(parameters.heading(name))


def test_presets_and_refusals():
    # The paper's parameters are the defaults (amcl's) with its narrow heading range.
    assert parameters.preset("paper") == {**parameters.defaults(), **parameters.heading("narrow")}
    assert parameters.heading("full") == {k: parameters.defaults()[k] for k in parameters.HEADING_KEYS}
    assert parameters.heading("full")["initial_heading_max"] == pytest.approx(math.pi)
    with pytest.raises(ValueError, match="unknown localizer preset"):
        parameters.preset("fastest")
    with pytest.raises(ValueError, match="laser_sigma_hit: must be in"):
        parameters.check({"laser_sigma_hit": -1})
