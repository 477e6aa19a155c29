"""Reading a bag recorded while a flight was localized: the localizer's poses, the ground truth
(PoseStamped in the map frame, or NavSatFix placed by the map's georeference), the filter's
statistics and the odometry (tf odom -> base_link)."""
import os

import numpy as np
import rosbag

from canopy_mcl.ros import messages as ros_messages


class BagError(ValueError):
    """A bag that cannot give the metrics: the message names the bag and what it lacks."""


def read_bag(path, pose_topic, truth_topic, stats_topic, odom_frame="odom", base_frame="base_link",
             georeference=None):
    """(truth [(t, x, y, yaw)], poses, skipped, stats, odometry, whether the truth is a NavSatFix)."""
    if not os.path.isfile(path):
        raise BagError(f"{path}: no such bag")
    try:
        bag = rosbag.Bag(path)
    except (rosbag.ROSBagException, OSError) as e:
        raise BagError(f"{path}: not a readable bag ({e})") from None
    with bag:
        topics = bag.get_type_and_topic_info().topics
        for topic in (pose_topic, truth_topic):
            if topic not in topics:
                raise BagError(f"{path}: no messages on {topic} (topics in the bag: {', '.join(sorted(topics)) or 'none'})")
        fixes = topics[truth_topic].msg_type == "sensor_msgs/NavSatFix"
        if fixes and georeference is None:
            raise BagError(f"{path}: {truth_topic} holds NavSatFix: give --map (the map's YAML or GeoTIFF) to place "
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
        raise BagError(f"{path}: no usable ground truth on {truth_topic}")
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
