"""canopy_mcl: canopy-based Monte Carlo localization in orchards from top-view imagery.

The Python side of the package: the synthetic orchard, and (later) orchard geometry,
trajectories, trunk maps, registration, metrics and campaigns. Per-step heavy work lives in the
C++ core (`canopy_mcl._core`, pybind11).
"""
