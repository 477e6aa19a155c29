"""Synthetic orchards: top-view UAV snapshots with exact ground truth (the default data set)."""
from .conditions import SnapshotCondition, make_conditions, sun_position
from .dataset import (MAP_RESOLUTION, STREAM_RESOLUTION, DatasetRequest, aisle_ends, aisle_poses, load_ground_truth,
                      write_dataset)
from .layout import Orchard, OrchardSpec, Tree, canopy_outline, make_orchard, tree_label
from .noise import WorldNoise
from .render import Rendered, Vehicle, render
from .view import View, snapshot_view
