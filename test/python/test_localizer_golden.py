"""The filter's results do not change unnoticed: a short seeded run on a small orchard, on each of
the four filter paths (two resamplers x two laser models), must give exactly the estimates
recorded in test/data/localizer_golden.csv (bit for bit, as float.hex).

A change that means to alter the filter's results rewrites the file on purpose:
    /usr/bin/python3 test/python/test_localizer_golden.py --write
and says so in its commit."""
import csv
import os
import sys

import cv2
import numpy as np

from canopy_mcl import _core

from canopy_mcl.localization import parameters

GOLDEN = os.path.join(os.path.dirname(__file__), "..", "data", "localizer_golden.csv")
RESOLUTION = 0.1
PATHS = [("amcl", "likelihood_field"), ("amcl", "mrpt_likelihood_field"),
         ("mrpt", "likelihood_field"), ("mrpt", "mrpt_likelihood_field")]


def orchard():
    """30 x 30 m: crowns of 1.2 m radius every 4 m along rows 5 m apart (along x), three missing."""
    mask = np.zeros((300, 300), np.uint8)
    missing = {(1, 2), (3, 4), (4, 1)}
    for i, y in enumerate(np.arange(2.5, 30, 5.0)):
        for j, x in enumerate(np.arange(2.0, 30, 4.0)):
            if (i, j) not in missing:
                cv2.circle(mask, (int(x / RESOLUTION), int(y / RESOLUTION)), int(1.2 / RESOLUTION), 255, -1)
    return mask


def run(resampler, model):
    mask = orchard()
    canopy_map = _core.build_canopy_map(mask, RESOLUTION)
    params = {**parameters.preset("paper"), "max_particles": 5000, "kld_resampler": resampler,
              "laser_model_type": model, "seed": 7}
    loc = _core.Localizer(canopy_map["image"], RESOLUTION, params)
    n = 300
    x = np.linspace(4.0, 4.0 + 0.05 * n, n)
    truth = np.column_stack([x, np.full(n, 15.0), np.zeros(n)])   # along the middle aisle
    out = loc.simulate(mask, truth, truth, RESOLUTION, scan_sigma=0.02, noise_seed=3)
    return out.estimate, out.particles


def test_every_filter_path_finds_the_robot():
    # the MRPT reference paths (kld_resampler mrpt, laser_model_type mrpt_likelihood_field) too
    for resampler, model in PATHS:
        est, _ = run(resampler, model)
        end = np.array([19.0, 15.0])   # the run's last true position
        assert np.hypot(*(est[-1, :2] - end)) < 0.3, (resampler, model, est[-1])


def test_a_seeded_run_does_not_depend_on_the_runs_before_it():
    # MRPT's global generator kept a cached Gaussian across seeding (localizer.cpp,
    # seedMrptGenerator): a campaign worker's runs then depended on the order they came in
    first, _ = run("mrpt", "likelihood_field")
    run("mrpt", "mrpt_likelihood_field")
    again, _ = run("mrpt", "likelihood_field")
    assert np.array_equal(first, again)


def rows():
    for resampler, model in PATHS:
        est, particles = run(resampler, model)
        for k in range(0, len(est), 10):
            yield [resampler, model, k, *(float(v).hex() for v in est[k]), int(particles[k])]


def test_the_filter_gives_the_recorded_estimates():
    with open(GOLDEN) as f:
        recorded = [r for r in csv.reader(f)][1:]
    now = [[str(v) for v in r] for r in rows()]
    assert len(now) == len(recorded)
    for a, b in zip(now, recorded):
        assert a == b, f"{a[0]}/{a[1]} step {a[2]}: now {a[3:]}, recorded {b[3:]}"


if __name__ == "__main__" and "--write" in sys.argv:
    with open(GOLDEN, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["kld_resampler", "laser_model_type", "step", "x", "y", "yaw", "particles"])
        w.writerows(rows())
    print(f"wrote {GOLDEN}")


def test_the_search_keeps_sampling_the_map_when_asked():
    # search_random_share: random draws in each resampling until the filter first settles
    mask = orchard()
    canopy_map = _core.build_canopy_map(mask, RESOLUTION)
    drawn = {}
    for share in (0.0, 0.2):
        params = {**parameters.preset("paper"), "max_particles": 5000, "seed": 7, "search_random_share": share}
        loc = _core.Localizer(canopy_map["image"], RESOLUTION, params)
        random = []
        for k in range(20):   # the first second of the aisle drive: still searching
            x = 4.0 + 0.25 * k
            s = _core.virtual_scan(mask, x / RESOLUTION - 0.5, mask.shape[0] - 15.0 / RESOLUTION - 0.5, RESOLUTION)
            r = loc.update((x, 15.0, 0.0), s["ranges"], s["angle_min"], s["angle_increment"], s["range_max"])
            if r.resampled and not r.seeded:   # not the search's draws from a scan
                random.append(r.random_particles / max(1, loc.estimate().particles))
        drawn[share] = random
    assert max(drawn[0.0]) == 0
    assert min(drawn[0.2]) > 0.1 and max(drawn[0.2]) < 0.3, drawn[0.2]
