# The turning campaign (campaign_turning.yaml) seen by a camera that flies: the low-altitude
# stream rendered through the default flight profile (flight_default.yaml: 25 m +- 2 m, yaw
# drifting and turning with the robot, tilt up to 4 degrees, 1920 x 1080 at 80 degrees, k1 -0.1,
# the vehicle anywhere in the frame's middle half, 10 Hz, 2 % of frames dropped) over each
# tracking image with its crowns raised, scanned as the VirtualScanNodelet's camera front end
# scans it. Each trajectory's frames are rendered once (DIR/frames/) for its ten repetitions.
# Only the canopies: the trunk reference has no camera.
#   rosrun canopy_mcl run_campaign $(rospack find canopy_mcl)/config/campaign_camera.yaml --out DIR
name: table6_camera
heading: full
vehicle: diff
camera: perspective
flight: flight_default.yaml    # relative to this file's folder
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
instances: [canopies]
noise:
  - {name: none}
repetitions: 10
seed: 1
time_limit: 600                # s per run; a run over it is recorded as failed
