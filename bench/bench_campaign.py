#!/usr/bin/env python3
"""Benchmark: a fixed fraction of the default campaign (config/campaign_table6.yaml, the size of
the paper's Table 6: 800 runs) on a local Dask cluster of this machine's cores; runs per minute
and the time the whole campaign would take (target <= 30 min on 2 cores).

The fraction: the first pair of each plot, the five trajectories, both instances, 2 of the 10
repetitions = 40 runs, 1/20 of the campaign; same trajectories, instances and orchards, so the
mix of short and long, converging and lost runs is the campaign's. Orchard synthesis is timed
apart (the full campaign does it once too). The offline runner's speed as a multiple of real
time is the runs' driven seconds over their wall seconds, per instance; the baseline in the
same command is the campaign's throughput against the one-core sum of its run times (how well
the cluster keeps the cores busy).
"""
import os
import sys
import tempfile
import time

import yaml

from canopy_mcl.campaigns import runner as campaign
from canopy_mcl.campaigns.config import parse, runs

CONFIG = os.path.join(os.path.dirname(__file__), "..", "config", "campaign_table6.yaml")
FULL_RUNS = 800


def main():
    with open(CONFIG) as f:
        data = yaml.safe_load(f)
    firsts = {}
    for p in data["pairs"]:
        firsts.setdefault(p["orchard"], p)
    data["pairs"] = list(firsts.values())
    data["repetitions"] = 2
    c = parse(data, os.path.dirname(CONFIG))
    total = len(runs(c))
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        campaign.prepare_orchards(c, out, progress=lambda s: None)
        synth = time.perf_counter() - t0
        with campaign.local_client() as client:
            report = campaign.run_campaign(c, out, client, progress=False, log=lambda s: None)
        if report.failed:
            print(f"{len(report.failed)} runs failed: {report.failed[:3]}")
            return 1
        per = {}
        for s in campaign.finished_results(c, out).values():
            inst = s["id"].split("/")[3]
            driven, wall = per.get(inst, (0.0, 0.0))
            per[inst] = (driven + s["duration_s"], wall + s["seconds"])
    rpm = campaign.runs_per_minute(report)
    one_core = sum(w for _, w in per.values())
    print(f"{total} runs ({total / FULL_RUNS:.0%} of the {FULL_RUNS}-run campaign) on {os.cpu_count()} cores: "
          f"{report.seconds:.0f} s, {rpm:.1f} runs per minute (orchard synthesis apart: {synth:.0f} s)")
    print(f"  the {FULL_RUNS}-run campaign at this rate: {FULL_RUNS / rpm:.1f} min (target <= 30 min), "
          f"plus the synthesis of its two orchards")
    for inst, (driven, wall) in sorted(per.items()):
        print(f"  {inst:8s}: {driven / wall:5.0f}x real time per run ({driven:.0f} s driven in {wall:.0f} s of runs)")
    print(f"  baseline, the same runs back to back on one core: {one_core:.0f} s; the cluster's wall time is "
          f"{report.seconds / one_core:.2f} of it")
    return 0


if __name__ == "__main__":
    sys.exit(main())
