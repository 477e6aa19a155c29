"""play_experiment: the experiment's live ROS path (launch/experiment.launch runs it).

Plays one trajectory, repetition after repetition, into running LocalizationNodelets (one per
instance, in namespaces `canopies` and `trunks`), in simulated time at `~rate_factor` x real
time (canopy_mcl.ros.live_experiment), and writes the same results as run_experiment
(per-repetition CSVs, metrics.json, pictures) into `~out`.

Private parameters: map_image, tracking_image, resolution, trajectory (default wide_passage),
vehicle (omni: the paper's; diff: a differential-drive robot that turns, its scans in its frame),
repetitions (3), seed (1), rate_factor (10), instances ("canopies,trunks"), registration
(auto), scan_noise, odom_sigma_x/y, odom_mu_x/y, out.
"""
import os
import sys

import rosgraph
import rospy

from canopy_mcl.cli.common import ToolError, tool_parser
from canopy_mcl.cli.experiment_args import NOISE_OPTIONS
from canopy_mcl.experiments import metrics, noise as sensor_noise
from canopy_mcl.experiments.metrics import format_table
from canopy_mcl.experiments.runner import check_out_dir, write_experiment
from canopy_mcl.experiments.scene import INSTANCES, prepare_scene
from canopy_mcl.experiments.vehicles import DEFAULT_VEHICLE, VEHICLES
from canopy_mcl.perception.imagery import read_top_view
from canopy_mcl.ros.live_experiment import LiveError, LivePlayer

REQUIRED = ("map_image", "tracking_image", "resolution", "out")


def param(name, default=None):
    return rospy.get_param(f"~{name}", default)


def instances_param():
    instances = [s.strip() for s in str(param("instances", ",".join(INSTANCES))).split(",") if s.strip()]
    bad = [s for s in instances if s not in INSTANCES]
    if bad:
        raise ToolError(f"~instances: unknown instance(s) {bad} (known: {', '.join(INSTANCES)})")
    return instances


def noise_param():
    return sensor_noise.NoiseModel(*(float(param(flag[2:].replace("-", "_"), 0.0)) for flag, _, _ in NOISE_OPTIONS))


def scene_and_trajectory(seed):
    map_view, tracking_view = read_top_view(param("map_image")), read_top_view(param("tracking_image"))
    scene = prepare_scene(map_view.bgr, tracking_view.bgr, float(param("resolution")), param("registration", "auto"),
                          seed=seed, map_valid=map_view.valid, tracking_valid=tracking_view.valid)
    vehicle = param("vehicle", DEFAULT_VEHICLE)
    if vehicle not in VEHICLES:
        raise ToolError(f"~vehicle must be one of {', '.join(VEHICLES)}, got '{vehicle}'")
    return scene, scene.trajectory(param("trajectory", "wide_passage"), vehicle, seed=seed)


def summary_line(results):
    parts = []
    for ns, result in results.items():
        m = metrics.compute([result.as_metrics_input()])
        parts.append(f"{ns} " + (f"in band after {m.settling_time:.1f} s, in-band rate {m.in_band_rate:.2f}"
                                 if m.settling_time is not None else "never in band")
                     + f", final error {m.final_error:.2f} m")
    return "; ".join(parts)


def main(argv=None):
    # --help and the master check before init_node, which would wait for a master forever.
    args = rospy.myargv(sys.argv if argv is None else ["play_experiment"] + list(argv))[1:]
    tool_parser("play_experiment", __doc__).parse_args(args)
    if not rosgraph.is_master_online():
        raise ToolError(f"no ROS master at {rosgraph.get_master_uri()}: run it with roslaunch (launch/experiment.launch "
                        "starts one) or start roscore first")
    rospy.init_node("play_experiment")
    missing = [name for name in REQUIRED if param(name) in (None, "")]
    if missing:
        rospy.logfatal(f"play_experiment: the parameter ~{missing[0]} is required")
        return 2
    check_out_dir(param("out"), overwrite=True)   # before the experiment, not after it
    instances, noise = instances_param(), noise_param()
    repetitions, seed, rate_factor = int(param("repetitions", 3)), int(param("seed", 1)), float(param("rate_factor", 10.0))
    scene, trajectory = scene_and_trajectory(seed)
    rospy.loginfo(f"play_experiment: {trajectory.name}, {trajectory.duration:.0f} s x {repetitions} "
                  f"repetitions at {rate_factor:g}x real time, instances {instances}")
    results = {ns: [] for ns in instances}
    try:
        player = LivePlayer(scene, instances)
        for rep in range(repetitions):
            played = player.repetition(trajectory, noise, seed + rep, rate_factor)
            if played is None:   # ROS shut down
                return 1
            for ns, result in played.items():
                result.repetition = rep
                results[ns].append(result)
            rospy.loginfo(f"play_experiment: repetition {rep + 1}/{repetitions}: {summary_line(played)}")
    except LiveError as e:
        rospy.logfatal(f"play_experiment: {e}")
        return 1
    write_experiment(scene, trajectory, param("out"), results, noise, seed, None, overwrite=True,
                     inputs={"map_image": param("map_image"), "tracking_image": param("tracking_image"),
                             "resolution": scene.resolution, "path": "live ROS", "rate_factor": rate_factor})
    print(format_table({ns: metrics.compute([r.as_metrics_input() for r in reps]) for ns, reps in results.items()}))
    print(f"results in {os.path.abspath(param('out'))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
