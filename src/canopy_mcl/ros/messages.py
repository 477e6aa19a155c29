"""ROS messages of the experiment tools (play_experiment, record_flight, bag_metrics): odometry
tf, ground truth, virtual scans, maps and image frames out; amcl_pose records back in.
Only these tools import rospy's message modules; the rest of the package stays ROS-free."""
import math

import numpy as np
from geometry_msgs.msg import PointStamped, PoseStamped, TransformStamped
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import CameraInfo, Image, LaserScan, NavSatFix, NavSatStatus
from std_msgs.msg import Header
from tf2_msgs.msg import TFMessage

from canopy_mcl import _core


def _yaw_quaternion(q, yaw):
    q.z, q.w = np.sin(yaw / 2), np.cos(yaw / 2)


def odometry_tf(stamp, pose, odom_frame="odom", base_frame="base_link"):
    """TFMessage odom -> base_link at `pose` (x, y, yaw)."""
    t = TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, odom_frame, base_frame
    t.transform.translation.x, t.transform.translation.y = float(pose[0]), float(pose[1])
    _yaw_quaternion(t.transform.rotation, float(pose[2]))
    return TFMessage(transforms=[t])


def nadir_camera_tf(stamp, image_yaw, compass_frame="uav_enu", camera_frame="uav_camera", height=25.0):
    """TFMessage compass -> camera: a camera looking straight down, `height` m up, the image's x
    axis (its columns) at `image_yaw` rad counter-clockwise from east (0: a north-up image), the
    compass frame ENU (REP 103). The optical frame (x right, y down, z forward): turned by pi
    about x, then by image_yaw about the vertical."""
    t = TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, compass_frame, camera_frame
    t.transform.translation.z = float(height)
    half = float(image_yaw) / 2   # q = q_z(yaw) * q_x(pi)
    t.transform.rotation.x, t.transform.rotation.y = np.cos(half), np.sin(half)
    t.transform.rotation.z = t.transform.rotation.w = 0.0
    return TFMessage(transforms=[t])


def _matrix_quaternion(q, r):
    """q (geometry_msgs/Quaternion) of the rotation matrix r (3 x 3, proper)."""
    r = np.asarray(r, float)
    w = np.sqrt(max(0.0, 1.0 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    x = np.copysign(np.sqrt(max(0.0, 1.0 + r[0, 0] - r[1, 1] - r[2, 2])) / 2, r[2, 1] - r[1, 2])
    y = np.copysign(np.sqrt(max(0.0, 1.0 - r[0, 0] + r[1, 1] - r[2, 2])) / 2, r[0, 2] - r[2, 0])
    z = np.copysign(np.sqrt(max(0.0, 1.0 - r[0, 0] - r[1, 1] + r[2, 2])) / 2, r[1, 0] - r[0, 1])
    n = np.sqrt(w * w + x * x + y * y + z * z)
    q.w, q.x, q.y, q.z = w / n, x / n, y / n, z / n


def camera_tf(stamp, rotation, height, compass_frame="uav_enu", camera_frame="uav_camera"):
    """TFMessage compass -> camera: the camera `height` m above the ground under it, turned by
    `rotation` (3 x 3, the compass frame's axes from the optical frame's: x right, y down, z
    along the axis); the compass frame ENU (REP 103) on the ground."""
    t = TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, compass_frame, camera_frame
    t.transform.translation.z = float(height)
    _matrix_quaternion(t.transform.rotation, rotation)
    return TFMessage(transforms=[t])


def camera_info(stamp, camera, frame):
    """sensor_msgs/CameraInfo of a _core.PinholeCamera (plumb_bob)."""
    k = np.asarray(camera.K, float)
    d = list(camera.D) + [0.0] * (5 - len(camera.D)) if camera.D else [0.0] * 5
    p = np.zeros((3, 4))
    p[:, :3] = k
    return CameraInfo(header=Header(stamp=stamp, frame_id=frame), width=camera.width, height=camera.height,
                      distortion_model="plumb_bob", D=d, K=k.ravel().tolist(),
                      R=np.eye(3).ravel().tolist(), P=p.ravel().tolist())


def pixel_point(stamp, pixel, frame):
    """geometry_msgs/PointStamped of an image pixel (x right, y down)."""
    out = PointStamped(header=Header(stamp=stamp, frame_id=frame))
    out.point.x, out.point.y = float(pixel[0]), float(pixel[1])
    return out


def georeference_tf(georeference, utm_frame="utm", map_frame="map", stamp=None):
    """TFMessage utm -> map (REP 105) of a perception.georeference.Georeference, for /tf_static."""
    t = TransformStamped()
    if stamp is not None:
        t.header.stamp = stamp
    t.header.frame_id, t.child_frame_id = utm_frame, map_frame
    t.transform.translation.x, t.transform.translation.y = georeference.easting, georeference.northing
    _yaw_quaternion(t.transform.rotation, georeference.yaw)
    return TFMessage(transforms=[t])


def ground_truth(stamp, pose, frame="map"):
    msg = PoseStamped(header=Header(stamp=stamp, frame_id=frame))
    msg.pose.position.x, msg.pose.position.y = float(pose[0]), float(pose[1])
    _yaw_quaternion(msg.pose.orientation, float(pose[2]))
    return msg


def laser_scan(stamp, scan, ranges, frame="base_link"):
    """LaserScan from a _core.virtual_scan result, with `ranges` (the scan's, noisy or not)."""
    return LaserScan(header=Header(stamp=stamp, frame_id=frame), angle_min=scan["angle_min"],
                     angle_max=scan["angle_max"], angle_increment=scan["angle_increment"],
                     range_min=scan["range_min"], range_max=scan["range_max"],
                     ranges=np.asarray(ranges, np.float32).tolist())


def occupancy_grid(map_image, resolution, frame, stamp=None, origin=(0.0, 0.0, 0.0)):
    """The map image (paper encoding) as map_server would publish it; origin (x, y, yaw): its
    bottom-left cell's pose in `frame`."""
    h, w = map_image.shape
    msg = OccupancyGrid()
    msg.header.frame_id = frame
    if stamp is not None:
        msg.header.stamp = msg.info.map_load_time = stamp
    msg.info.resolution, msg.info.width, msg.info.height = resolution, w, h
    msg.info.origin.position.x, msg.info.origin.position.y = float(origin[0]), float(origin[1])
    msg.info.origin.orientation.z, msg.info.origin.orientation.w = math.sin(origin[2] / 2), math.cos(origin[2] / 2)
    msg.data = _core.occupancy_data(map_image).tolist()
    return msg


def nav_sat_fix(stamp, frame, latitude, longitude, covariance_en=None):
    """sensor_msgs/NavSatFix of a position given by latitude and longitude (degrees), without
    altitude; covariance_en: its 2 x 2 covariance east-north (m^2), approximated (grid axes)."""
    msg = NavSatFix(header=Header(stamp=stamp, frame_id=frame), latitude=float(latitude), longitude=float(longitude),
                    altitude=float("nan"))
    msg.status.status, msg.status.service = NavSatStatus.STATUS_FIX, 0
    if covariance_en is not None:
        c = np.asarray(covariance_en, float)
        msg.position_covariance = [c[0, 0], c[0, 1], 0.0, c[1, 0], c[1, 1], 0.0, 0.0, 0.0, 0.0]
        msg.position_covariance_type = NavSatFix.COVARIANCE_TYPE_APPROXIMATED
    return msg


def bgr_image(stamp, image, frame):
    h, w = image.shape[:2]
    return Image(header=Header(stamp=stamp, frame_id=frame), height=h, width=w, encoding="bgr8",
                 step=w * 3, data=np.ascontiguousarray(image).tobytes())


def pose_record(msg):
    """geometry_msgs/PoseWithCovarianceStamped -> (t, x, y, yaw, 3x3 covariance of x, y, yaw)."""
    p = msg.pose.pose
    yaw = 2 * np.arctan2(p.orientation.z, p.orientation.w)
    c = np.array(msg.pose.covariance).reshape(6, 6)[np.ix_([0, 1, 5], [0, 1, 5])]
    return (msg.header.stamp.to_sec(), p.position.x, p.position.y, yaw, c)


def pose_stamped_xyyaw(msg):
    p = msg.pose
    return (msg.header.stamp.to_sec(), p.position.x, p.position.y,
            2 * np.arctan2(p.orientation.z, p.orientation.w))
