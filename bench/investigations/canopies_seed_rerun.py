#!/usr/bin/env python3
"""The canopies' runs of a finished campaign again with another campaign seed (repetition k:
seed S + k) or other localization parameters, from the scenes the campaign prepared, through the
campaign's own run_repetition; metrics per experiment as the report computes them. It measures
how much of a campaign's canopy figures is the filter's chance (docs/campaigns.md), or what one
parameter does (docs/localization.md), at a fifth of the campaign's cost.

    bench/investigations/canopies_seed_rerun.py CAMPAIGN_DIR --config config/campaign_table6.yaml --seed 2
    bench/investigations/canopies_seed_rerun.py CAMPAIGN_DIR --config config/campaign_table6.yaml --seed 1 \
        --set do_beamskip=false

With the campaign's own seed and parameters it reproduces the campaign's canopy figures exactly.
Writes CAMPAIGN_DIR/canopies_seed_S[_NAME-VALUE...].json and prints the summary.
"""
import argparse
import json
import os
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor

import yaml

from canopy_mcl import _core
from canopy_mcl.campaigns import runner
from canopy_mcl.campaigns.config import load
from canopy_mcl.experiments import metrics
from canopy_mcl.experiments.noise import NoiseModel
from canopy_mcl.experiments.runner import run_repetition


def experiment(job):
    campaign_dir, config, seed, overrides, pair, trajectory = job
    c = load(config)
    scene, trajectories = runner.load_prepared(pair, os.path.join(campaign_dir, "scenes", pair))
    params = {**c.params, **overrides}
    reps = []
    for k in range(c.repetitions):
        r = run_repetition(scene, "canopies", trajectories[trajectory], NoiseModel(), seed + k, params)
        r.repetition = k
        reps.append(r.as_metrics_input())
    return {"pair": pair, "trajectory": trajectory, **metrics.compute(reps).as_dict()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign_dir")
    ap.add_argument("--config", required=True, help="the campaign's config")
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="a localization parameter over the config's (amcl's names, YAML values)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    a = ap.parse_args()
    c = load(a.config)
    overrides = {}
    for item in a.set:
        name, sep, value = item.partition("=")
        if not sep:
            sys.exit(f"--set {item}: expected NAME=VALUE")
        overrides[name] = yaml.safe_load(value)
    try:
        _core.check_localizer_params({**c.params, **overrides})
    except ValueError as e:
        sys.exit(f"--set: {e}")
    if not os.path.isdir(os.path.join(a.campaign_dir, "scenes")):
        sys.exit(f"{a.campaign_dir}: no scenes/ (run the campaign first)")
    jobs = [(a.campaign_dir, a.config, a.seed, overrides, p.name, t) for p in c.pairs for t in c.trajectories]
    with ProcessPoolExecutor(a.workers) as ex:
        out = list(ex.map(experiment, jobs))
    suffix = "".join(f"_{k}-{v}" for k, v in sorted(overrides.items()))
    with open(os.path.join(a.campaign_dir, f"canopies_seed_{a.seed}{suffix}.json"), "w") as f:
        json.dump(out, f, indent=1)
    for m in out:
        e = m["error_after_settling"]
        print(f"{m['pair']:>10} {m['trajectory']:<16} in-band {m['in_band_rate']:.3f}  error after settling "
              + (f"{e:.3f} m" if e is not None else "-"))
    ok = sum(m["convergence_rate"] >= 0.999 and m["in_band_rate"] >= 0.9 for m in out)
    errors = [m["error_after_settling"] for m in out if m["error_after_settling"] is not None]
    print(f"seed {a.seed}: {ok} of {len(out)} experiments at 10/10 with in-band >= 0.9; convergence "
          f"{statistics.mean(m['convergence_rate'] for m in out):.3f}, in-band "
          f"{statistics.mean(m['in_band_rate'] for m in out):.3f}, error after settling "
          f"{statistics.mean(errors):.3f} m (median {statistics.median(errors):.3f})")


if __name__ == "__main__":
    main()
