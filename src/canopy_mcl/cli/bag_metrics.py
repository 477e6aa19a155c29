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
import os

from canopy_mcl.cli.common import ToolError, tool_parser
from canopy_mcl.experiments.metrics import format_table
from canopy_mcl.experiments.runner import RepetitionResult, write_results
from canopy_mcl.ros.bags import odometry_at, read_bag, scan_validity
from canopy_mcl.ros.flight import run_from_poses


def parser():
    p = tool_parser("bag_metrics", __doc__)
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
    from canopy_mcl.perception.imagery import read_top_view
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
