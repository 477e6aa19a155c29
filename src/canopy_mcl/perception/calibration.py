"""Scale of an orchard image whose metres per pixel are not known."""
from canopy_mcl import _core

# The paper's plot A, measured on the ground (reference section 1).
PAPER_ROW_SPACING = 7.09
PAPER_TREE_SPACING = 5.86


def calibrate_scale(image, row_spacing=PAPER_ROW_SPACING, tree_spacing=PAPER_TREE_SPACING,
                    guess=0.026, mode="auto", iterations=2):
    """Metres per pixel of `image` (BGR) from its canopy centroids and the measured spacings.

    The extraction's area thresholds depend on the scale, so extract with a guess, estimate,
    and extract again with the estimate. Returns the last estimate (a dict from the core).
    """
    scale = guess
    estimate = None
    for _ in range(max(1, iterations)):
        result = _core.extract_canopies(image, scale, mode=mode)
        centroids = [c.centroid_px for c in result.canopies]
        estimate = _core.estimate_scale(centroids, row_spacing, tree_spacing)
        scale = estimate["metres_per_pixel"]
    return estimate
