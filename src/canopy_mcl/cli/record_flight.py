"""record_flight: a simulated flight into a rosbag, for localization.launch + rosbag play.

The robot drives a trajectory (one of the paper's, your own CSV or waypoints) over the orchard
of an image pair, as --vehicle drives it (omni: the paper's, heading 0; diff: a differential-drive
robot that turns); the bag holds what a real flight's bag would: the low-altitude image stream
(the registered tracking image, north-up, cropped around the vehicle: it is the centre pixel),
the UAV camera's orientation as tf uav_enu -> uav_camera (a nadir camera; uav_enu is ENU), the
wheel odometry as tf odom -> base_link (with the noise asked for; odom's axes are ENU, as a
robot's whose odometry fuses a compass), and the ground truth (geometry_msgs/PoseStamped in
map; on a georeferenced map image, a GeoTIFF, also sensor_msgs/NavSatFix on /ground_truth_fix). Replay it into the pipeline (the two compasses turn each scan into the robot's frame):

  roslaunch canopy_mcl localization.launch map_image:=MAP [map_resolution:=R] image:=/uav/image \\
            origin:=centre robot_compass_frame:=odom camera_compass_frame:=uav_enu use_sim_time:=true
  rosbag record -O result.bag /amcl_pose /ground_truth /localization/filter_stats /tf
  rosbag play --clock FLIGHT.bag
  rosrun canopy_mcl bag_metrics result.bag --out DIR

map_resolution is the map image's metres per pixel (not needed for a GeoTIFF); the stream is at
the map's scale, which the virtual scan takes from the map. /tf in the recording holds the filter's
map -> odom, without which bag_metrics scores the held estimate only.

The bag appears only once complete (written as FLIGHT.bag.part, then renamed).
"""
import os
import posixpath

import numpy as np
import rosbag
import rospy

from canopy_mcl.ros import messages as ros_messages

from canopy_mcl.experiments import noise as sensor_noise
from canopy_mcl.cli.common import ToolError, tool_parser
from canopy_mcl.cli.experiment_args import (add_camera_args, add_noise_args, add_scene_args, add_trajectory_args,
                                            camera_from, noise_from, scene_from, trajectory_from)
from canopy_mcl.ros.flight import crop_around
from canopy_mcl.frames import world_to_pixel


def parser():
    p = tool_parser("record_flight", __doc__)
    add_scene_args(p)
    add_trajectory_args(p)
    add_noise_args(p)
    add_camera_args(p)   # perspective: with sensor_msgs/CameraInfo, the camera's pose in tf and the vehicle's pixel
    p.add_argument("--frame-rate", type=float, default=None,
                   help="image frames per second, --camera ortho (default 10; odometry and ground truth come at "
                        "--rate); a perspective flight's is its profile's frame_rate_hz")
    p.add_argument("--crop", type=int, default=0, metavar="PX",
                   help="frame size in pixels (odd); default: the scan's reach (6.5 m) on each side")
    p.add_argument("--image-topic", default="/uav/image")
    p.add_argument("--marker", action="store_true",
                   help="draw the vehicle's marker (a purple triangle pointing forward) in each frame, where "
                        "no canopy hides it: the VirtualScanNodelet can read the heading from it "
                        "(heading_source marker or auto, origin detect)")
    p.add_argument("--start-time", type=float, default=1.0, help="s, the first stamp")
    p.add_argument("--out", required=True, help="the bag to write (FLIGHT.bag)")
    p.add_argument("--overwrite", action="store_true")
    return p


def compass_aligned(odom, start_yaw):
    """Odometry in a frame whose axes are the map's (ENU for a north-up map): the odometry,
    which starts at (0, 0, 0), turned by the robot's start heading."""
    c, s = np.cos(start_yaw), np.sin(start_yaw)
    out = odom.copy()
    out[:, 0], out[:, 1] = c * odom[:, 0] - s * odom[:, 1], s * odom[:, 0] + c * odom[:, 1]
    out[:, 2] = (odom[:, 2] + start_yaw + np.pi) % (2 * np.pi) - np.pi
    return out


def draw_marker(frame, yaw, resolution, canopy, length=0.6, width=0.45):
    """The vehicle's marker at the frame's centre (in place): a purple triangle pointing along
    `yaw` (rad, counter-clockwise from the image's x axis), its centroid at the centre, not
    drawn where `canopy` (the frame's canopy mask) hides it."""
    import cv2
    from canopy_mcl.synthetic.render import MARKER_BGR, marker_outline
    h, w = frame.shape[:2]
    xy = marker_outline(0.0, 0.0, yaw, length, width) / resolution
    poly = np.column_stack([(w - 1) / 2 + xy[:, 0], (h - 1) / 2 - xy[:, 1]])
    drawn = np.zeros((h, w), np.uint8)
    cv2.fillPoly(drawn, [np.round(poly * 16).astype(np.int32)], 255, cv2.LINE_8, 4)
    drawn[canopy > 0] = 0
    frame[drawn > 0] = MARKER_BGR


class OrthoFrames:
    """--camera ortho: north-up crops of the tracking image around the vehicle (its centre pixel),
    the camera's orientation as a nadir camera's tf."""

    def __init__(self, args, scene, trajectory):
        rate = 10.0 if args.frame_rate is None else args.frame_rate
        if not rate > 0:
            raise ToolError(f"--frame-rate must be > 0, got {rate}")
        self.crop = args.crop or 2 * int(np.ceil(6.5 / args.resolution)) + 1
        if self.crop % 2 != 1 or self.crop < 3:
            raise ToolError(f"--crop must be odd and >= 3 (the vehicle is the centre pixel), got {self.crop}")
        self.every = max(1, int(round(trajectory.rate / rate)))
        self.args, self.scene, self.height = args, scene, scene.shape[0]
        self.size = f"{self.crop} x {self.crop} px"

    def messages(self, k, stamp, pose):
        if k % self.every:
            return []
        args, scene = self.args, self.scene
        u, v = world_to_pixel(pose[:2], args.resolution, self.height)
        frame = crop_around(scene.tracking_aligned, u, v, self.crop)
        if args.marker:
            draw_marker(frame, pose[2], args.resolution, crop_around(scene.scan_masks["canopies"], u, v, self.crop))
        return [("/tf", ros_messages.nadir_camera_tf(stamp, 0.0)),
                (args.image_topic, ros_messages.bgr_image(stamp, frame, "uav_camera"))]


class PerspectiveFrames:
    """--camera perspective: frames through the flight profile's camera on a UAV that follows the
    robot (experiments.camera_flight), over the tracking image with its crowns raised; each with
    its CameraInfo, the camera's pose as tf uav_enu -> uav_camera (uav_enu: ENU, on the ground
    under the UAV) and the vehicle's pixel."""

    def __init__(self, args, scene, trajectory):
        from canopy_mcl import _core
        from canopy_mcl.experiments import camera_flight
        if args.frame_rate is not None:
            raise ToolError("--frame-rate applies to --camera ortho: a perspective flight's is its profile's "
                            "frame_rate_hz (--flight)")
        if args.crop or args.marker:
            raise ToolError("--crop and --marker apply to --camera ortho")
        self.profile = camera_from(args)
        self.camera = self.profile.camera()
        self.renderer = _core.ViewRenderer(self.camera)
        self.world = camera_flight.top_view_world(scene.tracking_aligned, scene.scan_masks["canopies"],
                                                  args.resolution, self.profile)
        self.frames = {f.step: f for f in camera_flight.flight_frames(trajectory.poses, trajectory.rate, self.profile)}
        self.args, self.render = args, camera_flight.render_frame
        self.size = f"{self.profile.width_px} x {self.profile.height_px} px"
        # beside the image, as image_transport's camera topics are
        self.info_topic = posixpath.join(posixpath.dirname(args.image_topic), "camera_info")
        self.pixel_topic = posixpath.join(posixpath.dirname(args.image_topic), "vehicle_pixel")

    def messages(self, k, stamp, pose):
        frame = self.frames.get(k)
        if frame is None:
            return []
        image = self.render(self.renderer, self.world, frame)
        r = np.asarray(frame.pose.rotation)
        # the pixel before the image: the nodelet takes the latest pixel when the image arrives
        return [("/tf", ros_messages.camera_tf(stamp, r, frame.pose.position[2])),
                (self.pixel_topic, ros_messages.pixel_point(stamp, frame.vehicle_px, "uav_camera")),
                (self.info_topic, ros_messages.camera_info(stamp, self.camera, "uav_camera")),
                (self.args.image_topic, ros_messages.bgr_image(stamp, image, "uav_camera"))]


def main(argv=None):
    args = parser().parse_args(argv)
    out = os.path.abspath(args.out)
    if os.path.exists(out) and not args.overwrite:
        raise ToolError(f"{out} exists (use --overwrite to replace it)")
    noise = noise_from(args)
    if noise.scan_sigma:
        raise ToolError("--scan-noise does not apply to an image stream (the scans are made when it is played)")
    camera_from(args)   # a bad --flight is refused before the scene is built
    scene = scene_from(args)
    trajectory = trajectory_from(args, scene)
    frames_of = (PerspectiveFrames if args.camera == "perspective" else OrthoFrames)(args, scene, trajectory)
    odom = compass_aligned(sensor_noise.odometry(trajectory.poses, noise, np.random.default_rng(args.seed)),
                           trajectory.poses[0, 2])
    fixes = None
    if args.georeference is not None:
        lat, lon = args.georeference.to_wgs84(trajectory.poses[:, 0], trajectory.poses[:, 1])
        fixes = np.column_stack([lat, lon])
    tmp = out + ".part"
    os.makedirs(os.path.dirname(out), exist_ok=True)
    frames = 0
    try:
        with rosbag.Bag(tmp, "w", compression=rosbag.Compression.LZ4) as bag:
            for k, (pose, od) in enumerate(zip(trajectory.poses, odom)):
                stamp = rospy.Time.from_sec(args.start_time + k / trajectory.rate)
                bag.write("/tf", ros_messages.odometry_tf(stamp, od), stamp)
                bag.write("/ground_truth", ros_messages.ground_truth(stamp, pose), stamp)
                if fixes is not None:   # the truth as an RTK receiver at the robot would give it
                    bag.write("/ground_truth_fix", ros_messages.nav_sat_fix(stamp, "base_link", *fixes[k]), stamp)
                messages = frames_of.messages(k, stamp, pose)
                for topic, msg in messages:
                    bag.write(topic, msg, stamp)
                frames += bool(messages)
                if k % int(10 * trajectory.rate) == 0:
                    print(f"  {k / trajectory.rate:5.0f} / {trajectory.duration:.0f} s", flush=True)
        os.replace(tmp, out)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    print(f"flight: {trajectory.duration:.0f} s, {frames} frames of {frames_of.size} ({args.camera}) on "
          f"{args.image_topic}, odometry tf and /ground_truth"
          f"{' (and /ground_truth_fix)' if fixes is not None else ''} at {trajectory.rate:g} Hz; "
          f"noise: {noise.describe()}")
    print(f"bag: {out} ({os.path.getsize(out) / 1e6:.0f} MB)")
    origin = "detect" if args.marker else "centre"
    stream = (f"stream_resolution:={args.resolution:g} origin:={origin}" if args.camera == "ortho"
              else f"camera:=true vehicle_pixel:={frames_of.pixel_topic} heading:=full")
    print(f"replay: roslaunch canopy_mcl localization.launch map_image:={os.path.abspath(args.map_image)} "
          f"map_resolution:={args.resolution:g} image:={args.image_topic} {stream} robot_compass_frame:=odom "
          f"camera_compass_frame:=uav_enu use_sim_time:=true, then rosbag play --clock {out}")
    return 0
