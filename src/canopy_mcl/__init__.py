"""canopy_mcl: canopy-based Monte Carlo localization in orchards from top-view imagery.

The Python side of the package, in layers (each imports only the ones above it; none imports
cli):
    _core          the C++ core (pybind11): extraction, maps, scans, the filter, paths
    frames, atomic map frame <-> pixels; files written whole or not at all
    synthetic/     the synthetic orchard (default data)
    perception/    imagery (GeoTIFF scale, no-data), geometry (the planting lattice, rows),
                   calibration, registration, evaluation, drawing
    localization/  parameters (the filter's parameter table, presets), simulation (offline runs)
    experiments/   trajectories, trunks, noise, metrics, plots, runner
    campaigns/     config, runner (Dask), report
    ros/           messages and flights (rosbag and live paths)
    cli/           the command-line tools: argument parsing and printing only
"""
# In a catkin devel space the package is split: this source folder, and the build's folder that
# holds _core and the generated messages. catkin's devel __init__ joins them, and puts the source
# folder first on sys.path; a process that inherits that sys.path (Dask's and multiprocessing's
# spawned workers) would find only this half. Join them here too.
from pkgutil import extend_path as _extend_path

__path__ = _extend_path(__path__, __name__)
del _extend_path
