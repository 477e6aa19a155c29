"""The shipped configuration agrees with the code that reads it."""
import os

import numpy as np
import yaml

from canopy_mcl.simulation import PAPER_LOCALIZATION

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config")


def test_nodelet_and_offline_runner_use_the_same_filter_parameters():
    # config/localization.yaml feeds the LocalizationNodelet (live and rosbag paths);
    # PAPER_LOCALIZATION the offline runner: an experiment must not change with the path.
    with open(os.path.join(CONFIG, "localization.yaml")) as f:
        nodelet = yaml.safe_load(f)
    for name, value in PAPER_LOCALIZATION.items():
        assert name in nodelet, f"config/localization.yaml lacks {name}"
        if isinstance(value, str):
            assert nodelet[name] == value, name
        else:
            assert np.isclose(nodelet[name], value, rtol=1e-9), (name, nodelet[name], value)
