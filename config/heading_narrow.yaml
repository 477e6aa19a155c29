# The heading range of the global start and of recovery particles, narrow: the paper's +-0.087 rad
# (the defaults of localization.yaml). Loaded over it by the launch files' heading:=narrow.
initial_heading_min: -0.087
initial_heading_max: 0.087
