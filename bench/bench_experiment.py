#!/usr/bin/env python3
"""Benchmark: the offline experiment runner's speed as a multiple of real time, for one
repetition of the wide-passage trajectory on the default synthetic orchard (target for canopies >= 100x;
trunks, the paper's reference instance, are timed beside them without one).

Medians over repetitions (seeds 1..N) in this process, after one warm-up repetition that builds
the localizer (done once per map in an experiment). Baseline in the same process: casting the
trajectory's scans alone (one per 30 Hz frame), the floor any runner of the protocol pays if it
scans every frame.
"""
import statistics
import tempfile
import time

import cv2

from canopy_mcl import _core
from canopy_mcl.experiments.runner import run_repetition
from canopy_mcl.experiments.scene import prepare_scene
from canopy_mcl.frames import world_to_pixel
from canopy_mcl.experiments.noise import NoiseModel
from canopy_mcl.synthetic import DatasetRequest, write_dataset

REPETITIONS = 7


def main():
    with tempfile.TemporaryDirectory() as tmp:
        gt = write_dataset(DatasetRequest(out_dir=tmp, seed=1, snapshots=2), progress=lambda s: None)
        res = gt["resolution"]
        m, t = (cv2.imread(f"{tmp}/{s['image']}") for s in gt["snapshots"])
    t0 = time.perf_counter()
    scene = prepare_scene(m, t, res)
    prep = time.perf_counter() - t0
    t0 = time.perf_counter()
    traj = scene.trajectory("wide_passage")
    planning = time.perf_counter() - t0
    print(f"default orchard, wide passage: {traj.length:.0f} m, {traj.duration:.1f} s at 30 Hz; "
          f"scene (registration, masks, maps) {prep:.1f} s, planning {planning:.2f} s, once per experiment")
    for instance in ("canopies", "trunks"):
        warm = run_repetition(scene, instance, traj, NoiseModel(), 0)
        secs = [run_repetition(scene, instance, traj, NoiseModel(), s).seconds for s in range(1, REPETITIONS + 1)]
        med = statistics.median(secs)
        print(f"  {instance:8s}: one repetition {med:.2f} s median of {REPETITIONS} "
              f"({min(secs):.2f}-{max(secs):.2f}) = {traj.duration / med:.0f}x real time "
              f"{'(target >= 100x)' if instance == 'canopies' else '(the reference instance: no target)'}; "
              f"first repetition, building the localizer: {warm.seconds:.2f} s")
    mask = scene.scan_masks["canopies"]
    px = world_to_pixel(traj.poses[:, :2], res, mask.shape[0])
    base = []
    for _ in range(REPETITIONS):
        t0 = time.perf_counter()
        for u, v in px:
            _core.virtual_scan(mask, u, v, res)
        base.append(time.perf_counter() - t0)
    b = statistics.median(base)
    print(f"  baseline, the {len(px)} scans alone: {b:.2f} s = {traj.duration / b:.0f}x real time")


if __name__ == "__main__":
    main()
