# The default campaign (campaign_table6.yaml) with robots that turn: a differential-drive robot
# whose heading follows the path (turning on the spot where it doubles back, in arcs at the
# headlands), its wheel odometry in its own frame, the filter's motion model diff-corrected, and
# a full-heading global start (+-pi, as amcl's global localization). Everything else is the
# default campaign's.
#   rosrun canopy_mcl run_campaign $(rospack find canopy_mcl)/config/campaign_turning.yaml --out DIR
name: table6_turning
heading: full
vehicle: diff
orchards:                      # generated into DIR/orchards/NAME (synthesize_orchard)
  - name: plot_a
    seed: 1
    snapshots: 5
  - name: plot_b               # a second plot: other seed, smaller crowns, more gaps
    seed: 2
    snapshots: 5
    spec: {canopy_radius: 2.0, missing_rate: 0.08}
pairs:                         # snapshot 0 is the map; the others are later flights
  - {orchard: plot_a, map: 0, tracking: 1}
  - {orchard: plot_a, map: 0, tracking: 2}
  - {orchard: plot_a, map: 0, tracking: 3}
  - {orchard: plot_a, map: 0, tracking: 4}
  - {orchard: plot_b, map: 0, tracking: 1}
  - {orchard: plot_b, map: 0, tracking: 2}
  - {orchard: plot_b, map: 0, tracking: 3}
  - {orchard: plot_b, map: 0, tracking: 4}
trajectories: [narrow_passage, wide_passage, s_patrol, fork_patrol, series_of_tasks]
instances: [canopies, trunks]
noise:
  - {name: none}
repetitions: 10
seed: 1
time_limit: 600                # s per run; a run over it is recorded as failed
