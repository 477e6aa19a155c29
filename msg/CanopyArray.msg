# The canopies found in one image.
Header header
canopy_mcl/Canopy[] canopies
