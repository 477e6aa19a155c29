# The small campaign `make demo` ends with: one small synthetic plot, two snapshot pairs, three
# trajectories, both instances, 2 repetitions = 24 runs (about a minute on 2 cores).
#   rosrun canopy_mcl run_campaign $(rospack find canopy_mcl)/config/campaign_demo.yaml --out DIR
#   rosrun canopy_mcl report DIR
name: demo
orchards:
  - name: plot
    seed: 5
    snapshots: 3
    spec: {rows: 5, trees_per_row: 8}
pairs:
  - {orchard: plot, map: 0, tracking: 1}
  - {orchard: plot, map: 0, tracking: 2}
trajectories: [narrow_passage, wide_passage, fork_patrol]
instances: [canopies, trunks]
noise:
  - {name: none}
repetitions: 2
seed: 1
time_limit: 300
