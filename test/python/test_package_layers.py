"""The Python package's layers (canopy_mcl/__init__.py): a module imports only the layers above
its own, and no library module imports the command-line tools."""
import ast
import os

import pytest

PACKAGE = os.path.join(os.path.dirname(__file__), "..", "..", "src", "canopy_mcl")
LAYERS = ["synthetic", "perception", "localization", "experiments", "campaigns", "ros", "cli"]


def imported_layers(path):
    tree = ast.parse(open(path).read(), path)
    found = set()
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for n in names:
            parts = n.split(".")
            if parts[0] == "canopy_mcl" and len(parts) > 1 and parts[1] in LAYERS:
                found.add(parts[1])
    return found


@pytest.mark.parametrize("layer", LAYERS[:-1])
def test_a_layer_imports_only_the_layers_above_it(layer):
    allowed = set(LAYERS[:LAYERS.index(layer) + 1])
    folder = os.path.join(PACKAGE, layer)
    for name in sorted(os.listdir(folder)):
        if name.endswith(".py"):
            wrong = imported_layers(os.path.join(folder, name)) - allowed
            assert not wrong, f"canopy_mcl/{layer}/{name} imports {sorted(wrong)}, a layer below its own"


def test_no_flat_modules_left_but_the_foundations():
    flat = sorted(n for n in os.listdir(PACKAGE) if n.endswith(".py"))
    assert flat == ["__init__.py", "atomic.py", "frames.py"], flat
