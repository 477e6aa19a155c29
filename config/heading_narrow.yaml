# The heading range of the global start and of recovery particles, narrow: the paper's +-0.087 rad
# (its vehicle never turns; the parameters' "paper" preset). Loaded over localization.yaml by the
# launch files' heading:=narrow (experiment.launch's default, as run_experiment's).
initial_heading_min: -0.087
initial_heading_max: 0.087
