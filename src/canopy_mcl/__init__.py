"""canopy_mcl: canopy-based Monte Carlo localization in orchards from top-view imagery.

The Python side of the package: the synthetic orchard, orchard geometry, trajectories, trunk
maps, registration, metrics, experiments and campaigns. Per-step heavy work lives in the C++
core (`canopy_mcl._core`, pybind11).
"""
# In a catkin devel space the package is split: this source folder, and the build's folder that
# holds _core and the generated messages. catkin's devel __init__ joins them, and puts the source
# folder first on sys.path; a process that inherits that sys.path (Dask's and multiprocessing's
# spawned workers) would find only this half. Join them here too.
from pkgutil import extend_path as _extend_path

__path__ = _extend_path(__path__, __name__)
del _extend_path
