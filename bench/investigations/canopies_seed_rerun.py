#!/usr/bin/env python3
"""The canopies' runs of a finished campaign again with another campaign seed (repetition k:
seed S + k), from the scenes the campaign prepared, through the campaign's own run_repetition;
metrics per experiment as the report computes them. It measures how much of a campaign's
canopy figures is the filter's chance (docs/campaigns.md) at a fifth of the campaign's cost.

    bench/investigations/canopies_seed_rerun.py CAMPAIGN_DIR --config config/campaign_table6.yaml --seed 2

With the campaign's own seed it reproduces the campaign's canopy figures exactly. Writes
CAMPAIGN_DIR/canopies_seed_S.json and prints the summary.
"""
import argparse
import json
import os
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor

from canopy_mcl.campaigns import runner
from canopy_mcl.campaigns.config import load
from canopy_mcl.experiments import metrics
from canopy_mcl.experiments.noise import NoiseModel
from canopy_mcl.experiments.runner import run_repetition


def experiment(job):
    campaign_dir, config, seed, pair, trajectory = job
    c = load(config)
    scene, trajectories = runner.load_prepared(pair, os.path.join(campaign_dir, "scenes", pair))
    reps = []
    for k in range(c.repetitions):
        r = run_repetition(scene, "canopies", trajectories[trajectory], NoiseModel(), seed + k, dict(c.params))
        r.repetition = k
        reps.append(r.as_metrics_input())
    return {"pair": pair, "trajectory": trajectory, **metrics.compute(reps).as_dict()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign_dir")
    ap.add_argument("--config", required=True, help="the campaign's config")
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    a = ap.parse_args()
    c = load(a.config)
    if not os.path.isdir(os.path.join(a.campaign_dir, "scenes")):
        sys.exit(f"{a.campaign_dir}: no scenes/ (run the campaign first)")
    jobs = [(a.campaign_dir, a.config, a.seed, p.name, t) for p in c.pairs for t in c.trajectories]
    with ProcessPoolExecutor(a.workers) as ex:
        out = list(ex.map(experiment, jobs))
    with open(os.path.join(a.campaign_dir, f"canopies_seed_{a.seed}.json"), "w") as f:
        json.dump(out, f, indent=1)
    ok = sum(m["convergence_rate"] >= 0.999 and m["in_band_rate"] >= 0.9 for m in out)
    errors = [m["error_after_settling"] for m in out if m["error_after_settling"] is not None]
    print(f"seed {a.seed}: {ok} of {len(out)} experiments at 10/10 with in-band >= 0.9; convergence "
          f"{statistics.mean(m['convergence_rate'] for m in out):.3f}, in-band "
          f"{statistics.mean(m['in_band_rate'] for m in out):.3f}, error after settling "
          f"{statistics.mean(errors):.3f} m (median {statistics.median(errors):.3f})")


if __name__ == "__main__":
    main()
