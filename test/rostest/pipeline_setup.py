"""Shared by the rostests that drive localization.launch: its map node started on an image."""
import atexit
import os
import signal
import subprocess
import time

import rospy
from std_srvs.srv import Empty


def stop(process, timeout=10):
    """A process started in its own group, ended as roslaunch ends one: SIGINT, then SIGKILL."""
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGINT)
        try:
            process.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)


def start_map_server(name, image, resolution=None, remaps=(), **params):
    """canopy_map_server `/name` on `image` (the launch files' map node for an image), its
    private parameters set first, `remaps` as "from:=to"; stopped when the test process exits."""
    rospy.set_param(f"/{name}/image", image)
    if resolution is not None:
        rospy.set_param(f"/{name}/resolution", resolution)
    for key, value in params.items():
        rospy.set_param(f"/{name}/{key}", value)
    process = subprocess.Popen(["rosrun", "canopy_mcl", "canopy_map_server", f"__name:={name}", *remaps],
                               start_new_session=True)
    atexit.register(stop, process)
    return process


def load_map(name, image, resolution, timeout=60.0):
    """The map node `/name` on `image`; returns once the localizer holds its map
    (global_localization is refused until then)."""
    process = start_map_server(name, image, resolution)
    rospy.wait_for_service("/global_localization", 30)
    deadline = time.time() + timeout
    while True:
        try:
            rospy.ServiceProxy("/global_localization", Empty)()
            return
        except rospy.ServiceException:
            assert process.poll() is None, f"the map node on {image} exited with status {process.returncode}"
            assert time.time() < deadline, "the localizer never got its map"
            time.sleep(0.5)
