# The heading range of the global start and of recovery particles, full: an unknown heading
# (+-pi, amcl's and the parameter table's default, as localization.yaml). Loaded over the
# parameters by the launch files' heading:=full (canopy_mcl.localization.parameters.heading("full")
# in Python says the same; a test keeps them equal).
initial_heading_min: -3.141592653589793
initial_heading_max: 3.141592653589793
