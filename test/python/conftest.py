"""Shared fixtures: small synthetic orchards, made once per test session."""
import os

import pytest

from canopy_mcl.synthetic import DatasetRequest, OrchardSpec, write_dataset

REAL_DATA = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared",
                                         "data", "real"))


def _quiet(_):
    pass


@pytest.fixture(scope="session")
def default_orchard(tmp_path_factory):
    """The demo's orchard (default spec, bare soil), 4 snapshots at map resolution."""
    out = tmp_path_factory.mktemp("default_orchard")
    gt = write_dataset(DatasetRequest(out_dir=str(out), seed=1, snapshots=4), progress=_quiet)
    return str(out), gt


@pytest.fixture(scope="session")
def grass_orchard(tmp_path_factory):
    out = tmp_path_factory.mktemp("grass_orchard")
    gt = write_dataset(DatasetRequest(out_dir=str(out), seed=1, snapshots=2,
                                      spec=OrchardSpec(ground_cover="grass")), progress=_quiet)
    return str(out), gt


@pytest.fixture
def real_data():
    if not os.path.isdir(REAL_DATA):
        pytest.skip(f"real orchard data not found at {REAL_DATA} (only present in CI and on "
                    "developer machines; see shared/data/README.md)")
    return REAL_DATA
