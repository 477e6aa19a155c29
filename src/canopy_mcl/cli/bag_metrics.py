"""bag_metrics: the experiment's metrics from a bag recorded while a flight was localized.

The bag needs the localizer's poses (geometry_msgs/PoseWithCovarianceStamped, amcl_pose) and
the ground truth: geometry_msgs/PoseStamped in the map frame, as record_flight writes it, or
sensor_msgs/NavSatFix (an RTK receiver's; record_flight's /ground_truth_fix on a GeoTIFF), placed
in the map by --map's georeference, each pose then scored at the first fix at or after it. With
--map on a georeferenced map the tracks are also written as tracks.geojson. With the filter's
statistics (canopy_mcl/FilterStats) it also has the valid-scan rate, over filter updates, and
the confidence flag (converged, the heaviest cluster's weight) in the per-step CSV and metrics.
Each pose is matched to the ground truth with the same stamp and held until the next one, as the
offline runner does. With the odometry in the bag (tf odom -> base_link at the ground truth's
stamps, as record_flight writes it), the error after settling is of the pose a robot would use:
the last pose composed with the odometry since. Writes what run_experiment writes for one repetition (repetition_00.csv,
metrics.json, error.png) and prints the table.
"""
import argparse
import os

import numpy as np
import rosbag

from canopy_mcl.ros import messages as ros_messages
from canopy_mcl.cli.common import ToolError
from canopy_mcl.experiments.metrics import format_table
from canopy_mcl.experiments.runner import RepetitionResult, write_results
from canopy_mcl.ros.flight import run_from_poses


def parser():
    p = argparse.ArgumentParser(prog="bag_metrics", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bag", help="bag recorded during playback")
    p.add_argument("--pose-topic", default="/amcl_pose")
    p.add_argument("--truth-topic", default="/ground_truth")
    p.add_argument("--stats-topic", default="/localization/filter_stats")
    p.add_argument("--odom-frame", default="odom")
    p.add_argument("--base-frame", default="base_link")
    p.add_argument("--map", metavar="MAP", help="the map's YAML (build_canopy_map's) or its GeoTIFF: its "
                   "georeference places a NavSatFix ground truth and the GeoJSON tracks")
    p.add_argument("--instance", default="canopies", help="the name the results are filed under")
    p.add_argument("--out", required=True, help="output folder (must not hold results, see --overwrite)")
    p.add_argument("--overwrite", action="store_true")
    return p


def georeference_of(path):
    """The Georeference of a map YAML or a GeoTIFF; ToolError when there is none."""
    from canopy_mcl import _core
    from canopy_mcl.perception.georeference import Georeference
    from canopy_mcl.perception.imagery import ImageError, read_top_view
    try:
        if path.lower().endswith((".yaml", ".yml")):
            g = _core.load_canopy_map(path)["georeference"]
            g = Georeference.from_dict(g) if g else None
            why = "its YAML has no georeference block (build_canopy_map writes one for a GeoTIFF)"
        else:
            view = read_top_view(path)
            g, why = view.georeference, view.georeference_note or "no georeference in the file"
    except (ValueError, OSError) as e:
        raise ToolError(f"--map {path}: {e}") from None
    if g is None:
        raise ToolError(f"--map {path}: {why}")
    return g


def read_bag(path, pose_topic, truth_topic, stats_topic, odom_frame="odom", base_frame="base_link",
             georeference=None):
    """(truth [(t, x, y, yaw)], poses, skipped, stats, odometry, whether the truth is a NavSatFix)."""
    if not os.path.isfile(path):
        raise ToolError(f"{path}: no such bag")
    try:
        bag = rosbag.Bag(path)
    except (rosbag.ROSBagException, OSError) as e:
        raise ToolError(f"{path}: not a readable bag ({e})") from None
    with bag:
        topics = bag.get_type_and_topic_info().topics
        for topic in (pose_topic, truth_topic):
            if topic not in topics:
                raise ToolError(f"{path}: no messages on {topic} (topics in the bag: {', '.join(sorted(topics)) or 'none'})")
        fixes = topics[truth_topic].msg_type == "sensor_msgs/NavSatFix"
        if fixes and georeference is None:
            raise ToolError(f"{path}: {truth_topic} holds NavSatFix: give --map (the map's YAML or GeoTIFF) to place "
                            "it in the map")
        truth, poses, skipped, odometry, stats = [], [], [], [], []
        for topic, msg, _ in bag.read_messages(topics=[pose_topic, truth_topic, stats_topic, "/tf"]):
            if topic == "/tf":
                for t in msg.transforms:
                    if t.header.frame_id.lstrip("/") == odom_frame and t.child_frame_id.lstrip("/") == base_frame:
                        q = t.transform.rotation
                        odometry.append((t.header.stamp.to_sec(), t.transform.translation.x,
                                         t.transform.translation.y, 2 * np.arctan2(q.z, q.w)))
            elif topic == truth_topic and fixes:
                if msg.status.status >= 0 and np.isfinite(msg.latitude) and np.isfinite(msg.longitude):
                    x, y = georeference.from_wgs84(msg.latitude, msg.longitude)
                    truth.append((msg.header.stamp.to_sec(), float(x), float(y), np.nan))   # a fix has no heading
            elif topic == truth_topic:
                truth.append(ros_messages.pose_stamped_xyyaw(msg))
            elif topic == pose_topic:
                poses.append(ros_messages.pose_record(msg))
            else:
                skipped.append((msg.header.stamp.to_sec(), msg.scan_skipped))
                stats.append((msg.header.stamp.to_sec(), msg.converged, msg.cluster_weight))
    if not truth:
        raise ToolError(f"{path}: no usable ground truth on {truth_topic}")
    return (np.array(sorted(truth)), sorted(poses, key=lambda r: r[0]), sorted(skipped),
            sorted(stats) if stats_topic in topics else None, sorted(odometry), fixes)


def odometry_at(times, records, tolerance=1e-6):
    """(N, 3) odometry at each of `times` from (stamp, x, y, yaw) records with those stamps, or
    None when some step has none."""
    if not records:
        return None
    stamps = np.array([r[0] for r in records])
    i = np.clip(np.searchsorted(stamps, times - tolerance), 0, len(stamps) - 1)
    if np.any(np.abs(stamps[i] - times) > tolerance):
        return None
    return np.array([r[1:] for r in records])[i]


def scan_validity(times, skipped):
    """Per step: the last filter update's scan was usable (held from update to update)."""
    valid = np.ones(len(times), bool)
    for t, was_skipped in skipped:
        i = int(np.searchsorted(times, t - 1e-6))
        valid[i:] = not was_skipped
    return valid


def main(argv=None):
    args = parser().parse_args(argv)
    georeference = georeference_of(args.map) if args.map else None
    truth, poses, skipped, stats, odom_records, fixes = read_bag(
        args.bag, args.pose_topic, args.truth_topic, args.stats_topic, args.odom_frame, args.base_frame, georeference)
    times = truth[:, 0]
    odometry = odometry_at(times, odom_records)
    run = run_from_poses(poses, times, truth[:, 1:], scan_validity(times, skipped), odometry=odometry,
                         stats=stats, match="at_or_after" if fixes else "stamp")
    matched = int(run.updated.sum())
    if matched == 0:
        raise ToolError(f"{args.bag}: none of the {len(poses)} poses on {args.pose_topic} has the stamp of a "
                        f"message on {args.truth_topic}: not the same flight, or the clock was not the bag's "
                        f"(play it with --clock, the nodes with use_sim_time)")
    print(f"{args.bag}: {len(times)} ground-truth poses over {times[-1] - times[0]:.0f} s, {len(poses)} "
          f"localizer poses ({matched} matched)" + ("" if stats is not None else
          f"; no {args.stats_topic}: valid-scan rate and confidence flag unknown, taken as 1 and none")
          + ("" if odometry is not None else f"; no tf {args.odom_frame} -> {args.base_frame} at the ground "
             "truth's stamps: errors are of the held pose only"))
    result = RepetitionResult(instance=args.instance, repetition=0, seed=0, run=run, seconds=0.0)
    m = write_results(args.out, {args.instance: [result]}, os.path.basename(args.bag), args.overwrite,
                      georeference=georeference)
    print(format_table(m))
    out = os.path.abspath(args.out)
    print(f"results in {out}: metrics.json, {args.instance}/repetition_00.csv; picture {os.path.join(out, 'error.png')}"
          + (f"; tracks {os.path.join(out, 'tracks.geojson')}" if georeference else ""))
    return 0
