"""The flight bags the ROS tests and the soak play: the default synthetic orchard and the start
of its narrow passage, recorded by record_flight as a user would record one."""
import os
import subprocess

import cv2

from canopy_mcl.experiments.scene import prepare_scene
from canopy_mcl.experiments.trajectories import Trajectory
from canopy_mcl.synthetic import DatasetRequest, write_dataset


def record_narrow_passage(folder, seconds, frame_rate, vehicle="omni", flight_profile=None):
    """A flight bag: the default synthetic orchard (seed 1, two
    snapshots) written into `folder`, and the first `seconds` of its narrow passage as `vehicle`
    drives it (experiments.vehicles) recorded with `rosrun canopy_mcl record_flight` at
    `frame_rate` images per second, or with `flight_profile` (a profile YAML) through its camera
    (--camera perspective, the profile's frame rate). Returns (the bag, the map image, the
    resolution)."""
    gt = write_dataset(DatasetRequest(out_dir=folder, seed=1, snapshots=2), progress=lambda s: None)
    map_img, trk = (os.path.join(folder, s["image"]) for s in gt["snapshots"])
    res = gt["resolution"]
    scene = prepare_scene(cv2.imread(map_img), cv2.imread(trk), res)
    full = scene.trajectory("narrow_passage", vehicle, seed=1)
    route = os.path.join(folder, "route.csv")
    Trajectory("narrow_passage_start", full.poses[:int(seconds * full.rate)], full.rate).write_csv(route)
    flight = os.path.join(folder, "flight.bag")
    stream = (["--frame-rate", str(frame_rate)] if flight_profile is None
              else ["--camera", "perspective", "--flight", flight_profile])
    subprocess.run(["rosrun", "canopy_mcl", "record_flight", "--map-image", map_img, "--tracking-image", trk,
                    "--resolution", str(res), "--trajectory-csv", route, *stream,
                    "--out", flight], check=True, stdout=subprocess.DEVNULL, timeout=600)
    return flight, map_img, res
