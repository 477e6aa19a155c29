# One localization filter update, for diagnosis and benchmarks (canopy_mcl/LocalizationNodelet,
# topic ~filter_stats).
Header header
uint32 particles                 # at the last published estimate (amcl_pose: after resampling)
float64 effective_sample_size    # of the particle weights then (a count)
uint32 valid_beams               # beams the laser model used
uint32 skipped_beams             # valid beams left out by beam skipping (do_beamskip: the map lacks what they hit)
bool scan_skipped                # every beam invalid (vehicle hidden): motion update only
uint32 skipped_scans             # such updates since the start
uint32 lost_scans                # scans that never reached the node (gaps in header.seq): the stream outran it
uint32 dropped_scans             # scans that reached the node but had no odometry for their time
bool resampled
bool seeded                      # the global search drew particles from this scan (its start or a reseed)
uint32 random_particles          # recovery particles added before this update
float64 update_time              # s spent in the filter
# Confidence of the last published estimate (a robot's rule: trust the pose while converged;
# thresholds in localizer.h)
float64 cluster_weight           # the heaviest particle cluster's share of the weight
uint32 clusters                  # clusters holding at least 5 % of the weight
bool converged                   # a single hypothesis: cluster_weight >= 0.9, its std <= 0.5 m
