#!/usr/bin/python3
"""Soak benchmark (make soak): the live pipeline, localization.launch in one nodelet manager (map,
virtual scan, localization), on a flight bag played with `rosbag play --loop` for a given time.
Every --every seconds the manager's resident memory (VmRSS) and CPU time (utime + stime) are
sampled from /proc, with the filter updates, lost and dropped scans of the interval (from
~filter_stats). Every --fuzz-every seconds one of the messages that once killed the manager
goes in (FUZZ, in turn): the manager must live, and the filter must report itself converged
again within --recover seconds. Written: soak.csv (one row per sample), soak.png (RSS and CPU over time) and
soak.json (the summary: the RSS growth in MB/h from the first sample to the last, the least-
squares slope over the second half of the samples, where a leak shows without the allocators'
early steps, and the median CPU share of one core).

  /usr/bin/python3 bench/soak.py --minutes 10 --out build/bench/soak
"""
import argparse
import csv
import json
import os
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "test", "rostest"))
from flights import record_narrow_passage  # noqa: E402  (the ROS tests' flight bag and their helpers)
from pipeline_setup import stop  # noqa: E402

SIM_SECONDS = 30      # of the narrow passage per loop


def fuzz_messages():
    """(name, topic, message type, message) of each bad message the soak mixes in."""
    import math
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import OccupancyGrid
    from sensor_msgs.msg import Image, LaserScan
    huge = Image(height=65536, width=21845, encoding="bgr8", step=65537, data=bytes(65536))
    wide = PoseWithCovarianceStamped()
    wide.header.frame_id = "map"
    wide.pose.pose.position.x = wide.pose.pose.position.y = 20.0
    wide.pose.pose.orientation.w = 1.0
    wide.pose.covariance = [1e16 if i in (0, 7, 35) else 0.0 for i in range(36)]
    nan_map = OccupancyGrid()
    nan_map.info.width, nan_map.info.height, nan_map.info.resolution = 50, 40, 0.1
    nan_map.info.origin.position.x = float("nan")
    nan_map.info.origin.orientation.w = 1.0
    nan_map.data = [0] * 1990 + [100] * 10
    flat = LaserScan(angle_min=-math.pi, angle_max=math.pi, angle_increment=0.0, range_min=0.1, range_max=6.5,
                     ranges=[2.0] * 360)
    flat.header.frame_id = "base_link"
    return [("an image whose height x step overflows 32 bits", "/uav/image", Image, huge),
            ("an initial pose of covariance 1e16", "/initialpose", PoseWithCovarianceStamped, wide),
            ("a map with a NaN origin", "/map", OccupancyGrid, nan_map),
            ("a scan with angle_increment 0", "/scan", LaserScan, flat)]


def free_port():
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def manager_pid(port, name="canopy_mcl_manager"):
    """The nodelet manager of our roscore (another soak or launch may run beside this one);
    roslaunch hands its nodes the master as http://HOST:PORT/."""
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                args = f.read().split(b"\0")
            with open(f"/proc/{pid}/environ", "rb") as f:
                env = f.read().split(b"\0")
        except OSError:
            continue
        uri = next((e for e in env if e.startswith(b"ROS_MASTER_URI=")), b"").rstrip(b"/")
        if f"__name:={name}".encode() in args and uri.endswith(f":{port}".encode()):
            return int(pid)
    return None


def sample(pid):
    """(RSS in MB, CPU seconds) of a process."""
    with open(f"/proc/{pid}/status") as f:
        rss_kb = next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    ticks = int(fields[11]) + int(fields[12])   # utime, stime (fields 14, 15 of proc(5))
    return rss_kb / 1024.0, ticks / os.sysconf("SC_CLK_TCK")


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    minutes = [r["t_s"] / 60 for r in rows]
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    a.plot(minutes, [r["rss_mb"] for r in rows], "o-")
    a.set_ylabel("RSS, MB")
    a.set_title("localization.launch on a looping flight bag")
    b.plot(minutes, [100 * r["cpu_share"] for r in rows], "o-")
    b.set_ylabel("CPU, % of one core")
    b.set_xlabel("minutes")
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--minutes", type=float, default=10.0, help="how long the bag loops")
    p.add_argument("--every", type=float, default=30.0, help="s between samples")
    p.add_argument("--frame-rate", type=float, default=10.0, help="image frames per second of the flight")
    p.add_argument("--play-rate", type=float, default=1.0, help="rosbag play -r (1: real time, as on a robot)")
    p.add_argument("--fuzz-every", type=float, default=30.0, help="s between bad messages (0: none)")
    p.add_argument("--recover", type=float, default=25.0, help="s the filter has to report itself converged again")
    p.add_argument("--out", required=True, help="folder for soak.csv, soak.png, soak.json")
    args = p.parse_args(argv)
    if not (args.minutes > 0 and args.every > 0 and args.minutes * 60 >= 2 * args.every):
        p.error("--minutes and --every must be > 0, with at least two samples")
    os.makedirs(args.out, exist_ok=True)
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{free_port()}")
    os.environ.update(env)   # for this process's rospy node
    procs = []
    with tempfile.TemporaryDirectory() as tmp:
        print(f"soak: recording a {SIM_SECONDS} s flight at {args.frame_rate:g} Hz ...", flush=True)
        flight, map_img, res = record_narrow_passage(tmp, SIM_SECONDS, args.frame_rate)
        port = env["ROS_MASTER_URI"].rsplit(":", 1)[1]
        log = open(os.path.join(args.out, "soak_launch.log"), "w")
        try:
            launch = subprocess.Popen(
                ["roslaunch", "-p", port, "canopy_mcl", "localization.launch", f"map_image:={map_img}",
                 f"map_resolution:={res}", "image:=/uav/image", f"stream_resolution:={res}", "origin:=centre", "robot_compass_frame:=odom", "camera_compass_frame:=uav_enu",
                 "use_sim_time:=true"], env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
            procs.append(launch)
            deadline = time.time() + 120
            while subprocess.run(["rosservice", "call", "/global_localization"], env=env,
                                 capture_output=True).returncode != 0:
                if time.time() > deadline or launch.poll() is not None:
                    raise RuntimeError(f"localization.launch did not come up; see {log.name}")
                time.sleep(1.0)
            pid = manager_pid(port)
            if pid is None:
                raise RuntimeError("no canopy_mcl_manager process found")

            import rospy
            from canopy_mcl.msg import FilterStats
            rospy.init_node("soak", anonymous=True, disable_signals=True)
            window = {"updates": 0, "lost": 0, "dropped": 0, "converged_at": None}

            def on_stats(s):
                window["updates"] += 1
                window["lost"], window["dropped"] = s.lost_scans, getattr(s, "dropped_scans", 0)
                if s.converged:
                    window["converged_at"] = time.perf_counter()
            rospy.Subscriber("/localization/filter_stats", FilterStats, on_stats, queue_size=100)
            fuzz = [(name, rospy.Publisher(topic, kind, queue_size=1), msg) for name, topic, kind, msg in fuzz_messages()]
            fuzzed = []   # (name, s after which the filter said converged again, or None)

            play = subprocess.Popen(["rosbag", "play", "--clock", "--loop", "-q", "-r", str(args.play_rate), flight],
                                    env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                    start_new_session=True)
            procs.append(play)
            rows = []
            t0 = time.perf_counter()
            rss0, cpu0 = sample(pid)
            last_t, last_cpu = 0.0, cpu0
            print(f"soak: {args.minutes:g} min, a sample every {args.every:g} s (manager pid {pid}, "
                  f"RSS {rss0:.1f} MB at start)", flush=True)
            pending = None   # the last bad message: (name, when sent)
            next_fuzz = args.fuzz_every if args.fuzz_every > 0 else float("inf")
            while True:
                next_t = (len(rows) + 1) * args.every
                if next_t > args.minutes * 60 + 1e-6:
                    break
                while time.perf_counter() - t0 < next_t:   # bad messages between the samples
                    now = time.perf_counter()
                    if pending and (window["converged_at"] or 0) > pending[1]:
                        fuzzed.append((pending[0], round(window["converged_at"] - pending[1], 1)))
                        pending = None
                    elif pending and now - pending[1] > args.recover:
                        fuzzed.append((pending[0], None))
                        pending = None
                    if pending is None and now - t0 >= next_fuzz:
                        name, pub, msg = fuzz[len(fuzzed) % len(fuzz)]
                        pub.publish(msg)
                        pending = (name, time.perf_counter())
                        next_fuzz += args.fuzz_every
                    time.sleep(min(0.2, max(0.0, t0 + next_t - time.perf_counter())))
                if launch.poll() is not None or play.poll() is not None:
                    raise RuntimeError(f"the pipeline or rosbag play ended early; see {log.name}")
                t = time.perf_counter() - t0
                rss, cpu = sample(pid)
                row = {"t_s": round(t, 1), "rss_mb": round(rss, 2), "cpu_share": round((cpu - last_cpu) / (t - last_t), 4),
                       "updates": window["updates"], "lost_scans": window["lost"], "dropped_scans": window["dropped"]}
                window["updates"] = 0
                rows.append(row)
                last_t, last_cpu = t, cpu
                print(f"  {t / 60:5.1f} / {args.minutes:g} min: RSS {rss:7.1f} MB, CPU {100 * row['cpu_share']:5.1f} % "
                      f"of a core, {row['updates']} filter updates, lost {row['lost_scans']}, "
                      f"dropped {row['dropped_scans']}", flush=True)
        finally:
            for proc in reversed(procs):
                stop(proc, 20)
            log.close()

    with open(os.path.join(args.out, "soak.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    plot(rows, os.path.join(args.out, "soak.png"))
    later = rows[1:]   # the first interval holds the start (the map, the first global localization)
    half = rows[len(rows) // 2:]   # allocators grow in steps early on: the second half shows a leak

    def slope(rs):
        return float(np.polyfit(np.array([r["t_s"] for r in rs]) / 3600.0, [r["rss_mb"] for r in rs], 1)[0])
    growth = (rows[-1]["rss_mb"] - rows[0]["rss_mb"]) / ((rows[-1]["t_s"] - rows[0]["t_s"]) / 3600.0)
    summary = {"minutes": args.minutes, "every_s": args.every, "play_rate": args.play_rate,
               "frame_rate": args.frame_rate, "loops": int(args.minutes * 60 * args.play_rate // SIM_SECONDS),
               "rss_start_mb": rss0, "rss_first_sample_mb": rows[0]["rss_mb"], "rss_end_mb": rows[-1]["rss_mb"],
               "rss_growth_mb_per_h": round(growth, 3), "rss_slope_second_half_mb_per_h": round(slope(half), 3),
               "rss_slope_after_first_mb_per_h": round(slope(later), 3),
               "cpu_share_median": float(np.median([r["cpu_share"] for r in later])),
               "filter_updates": sum(r["updates"] for r in rows), "lost_scans": rows[-1]["lost_scans"],
               "dropped_scans": rows[-1]["dropped_scans"],
               "fuzz": [{"message": n, "converged_again_after_s": t} for n, t in fuzzed],
               "fuzz_recovered": sum(t is not None for _, t in fuzzed), "fuzz_sent": len(fuzzed)}
    with open(os.path.join(args.out, "soak.json"), "w") as f:
        json.dump(summary, f, indent=1)
    print(f"soak: RSS {rss0:.1f} MB at start, {rows[0]['rss_mb']:.1f} at the first sample, {rows[-1]['rss_mb']:.1f} at "
          f"the end: {growth:+.2f} MB/h from the first sample, {summary['rss_slope_second_half_mb_per_h']:+.2f} MB/h "
          f"over the second half; "
          f"CPU {100 * summary['cpu_share_median']:.1f} % of one core (median); {summary['filter_updates']} filter "
          f"updates, {summary['lost_scans']} scans lost, {summary['dropped_scans']} dropped; bad messages: "
          f"{summary['fuzz_recovered']} of {summary['fuzz_sent']} followed by a converged filter within "
          f"{args.recover:g} s; {os.path.join(args.out, 'soak.png')}")
    for n, t in fuzzed:
        print(f"  {n}: {'converged again after %.1f s' % t if t is not None else 'not converged within %g s' % args.recover}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (RuntimeError, subprocess.CalledProcessError) as e:
        print(f"soak: error: {e}", file=sys.stderr)
        sys.exit(1)
