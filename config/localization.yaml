# canopy_mcl/LocalizationNodelet. Names as ROS amcl's where the meaning is the same; values:
# the paper's amcl.launch (reference section 1). Every parameter, its range and meaning:
# docs/parameters.md.

# Particles and KLD sampling (bins: 0.5 m x 0.5 m x 10 deg, as amcl's kd-tree)
min_particles: 1000
max_particles: 20000
kld_err: 0.01
kld_z: 0.99
kld_bin_xy: 0.5                # m   (not in amcl, whose kd-tree bins are fixed at these)
kld_bin_phi: 0.1745329252      # rad (10 deg)

# Filter update after this much motion; resample every resample_interval updates
update_min_d: 0.2              # m
update_min_a: 0.5235987756     # rad (pi/6)
resample_interval: 2

# Recovery (random particles while the fast likelihood average is below the slow one); 0 disables
recovery_alpha_slow: 0.001
recovery_alpha_fast: 0.1
recovery_start_std: 1.0        # m: the averages start once the filter has settled (not in amcl)
recovery_min_drop: 0.2         # random particles once the fast average is 20 % below the slow (not in amcl)
search_random_share: 0         # random draws per resampling until first settled (not in amcl; docs/localization.md)
global_candidates_per_bin: 10  # global start: candidates per KLD bin weighed with the first scan (not in amcl; 0: amcl's)

# KLD resampling: amcl (ours, amcl's order and draw; default) or mrpt (MRPT's KLD step, slower)
kld_resampler: amcl
selective_resampling: false    # true: resample only when the effective sample size is below half (amcl's)

# Heading of global-localization and recovery particles: amcl's +-pi (an unknown heading). The
# paper narrowed it to +-5 deg for a vehicle that never turns: heading:=narrow (heading_narrow.yaml).
initial_heading_min: -3.141592653589793
initial_heading_max: 3.141592653589793

# Laser model: likelihood_field (amcl's: 1 + sum p^3, the default, converges better here, see
# README) or mrpt_likelihood_field (MRPT's lmLikelihoodField_Thrun: product of beam likelihoods)
laser_model_type: likelihood_field
laser_max_beams: 30
laser_min_range: -1            # m; -1: the scan's range_min (as amcl)
laser_max_range: -1            # m; -1: the scan's range_max
laser_z_hit: 0.95
laser_z_rand: 0.05
laser_sigma_hit: 0.2           # m
laser_likelihood_max_dist: 2.0 # m
# amcl's beam skipping (amcl: likelihood_field_prob only, default false): beams that the map lacks the
# canopy of (trees planted since the map's flight) are left out instead of making the robot look lost
do_beamskip: true
beam_skip_distance: 0.5        # m
beam_skip_threshold: 0.3
beam_skip_error_threshold: 0.9

# Odometry: amcl's motion models (diff, omni, diff-corrected, omni-corrected; alpha1-5 as amcl's);
# the paper's vehicle is omnidirectional
odom_model_type: omni-corrected
odom_alpha1: 0.05
odom_alpha2: 0.05
odom_alpha3: 0.10
odom_alpha4: 0.05
odom_alpha5: 0.03

# Frames (REP 105) and tf
global_frame_id: map
odom_frame_id: odom
base_frame_id: base_link
transform_tolerance: 0.1       # s: the map -> odom transform is stamped this far ahead
tf_broadcast: true

# Odometry source: tf odom_frame_id -> base_frame_id (default), or nav_msgs/Odometry on "odom"
use_odom_topic: false

# The map: from the map topic, each new map restarting the filter (amcl's default, false: once
# from the static_map service); first_map_only: true keeps the first.
use_map_topic: true
first_map_only: false
# amcl's save_pose_rate (0.5 Hz) stores the last estimate as initial_pose_* on the parameter
# server, so that a restart in the same roscore resumes there; the package's start is global
# localization (the kidnapped robot), so -1: never.
save_pose_rate: -1
gui_publish_rate: -1           # Hz: particlecloud at most this often; -1: at every resampling

# Beams per scan: scans with another count are refused; 0 takes any count (each scan checked on its own)
expected_beams: 0

# Scans queued while the filter is busy (amcl: 100); each also waits there for the odometry at
# its time. Streams played many times faster than real time may need more: lost scans are
# counted (FilterStats lost_scans) and warned about; scans without odometry for their time are
# counted apart (dropped_scans). Time going back by more than 1 s (a bag loop) restarts the
# filter as on a new map (docs/ros.md).
scan_queue_size: 100

# Start: global localization (the kidnapped robot), unless initial_pose_x/y/a (and
# initial_cov_xx/yy/aa) are given.
seed: 1                        # of the filter's random draws (not in amcl)
# Threads that move and weigh the particles (not in amcl): a robot with spare cores gets a
# faster update (docs/performance.md); any count gives the same run, bit for bit.
threads: 1
