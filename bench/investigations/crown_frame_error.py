#!/usr/bin/env python3
"""How much of a synthetic campaign's error after settling is the scene's, not the filter's.

A synthetic orchard leans every crown of a later flight by one wind shift (ground_truth.yaml:
each snapshot's crown_shift_m), while the truth is the trunks' frame. A canopy map localizes the
robot against the crowns, so where the map flight's crowns and the tracking flight's differ by
d, the best a filter can do is to put the robot d off. This prints, per experiment of a finished
campaign (canopies, every noise model), the error after settling of the pose at every step as
the report computes it (trunks' frame), the same against the truth moved by d (the crowns'
frame), and |d|.

    bench/investigations/crown_frame_error.py CAMPAIGN_DIR [--config config/campaign_table6.yaml] [--plot PNG]

The mean |crown shift| is the floor of the campaign's mean error after settling: what a filter
that matched the crowns exactly would score. --plot draws each experiment's two errors against
its |crown shift|, with that floor.

The campaign's orchards must have been synthesized by a build that writes crown_shift_m.
"""
import argparse
import json
import os
import sys

import numpy as np
import pandas as pd
import yaml

from canopy_mcl import atomic
from canopy_mcl.campaigns import runner
from canopy_mcl.campaigns.config import load, runs
from canopy_mcl.experiments.metrics import first_in_band


def crown_shift(out_dir, pair):
    with open(os.path.join(out_dir, "orchards", pair.orchard, "ground_truth.yaml")) as f:
        snaps = yaml.safe_load(f)["snapshots"]
    try:
        return np.subtract(snaps[pair.map]["crown_shift_m"], snaps[pair.tracking]["crown_shift_m"])
    except KeyError:
        raise SystemExit(f"{pair.orchard}'s ground_truth.yaml has no crown_shift_m: synthesize it again")


def errors_after_settling(csv, shift):
    d = pd.read_csv(csv)
    t0 = first_in_band(d.t.values, d.error.values)   # the paper's settling: first entry
    if t0 is None:
        return None
    s = d.t.values >= t0
    crowns = np.hypot(d.pose_x.values[s] - (d.true_x.values[s] + shift[0]),
                      d.pose_y.values[s] - (d.true_y.values[s] + shift[1]))
    return float(np.nanmean(d.pose_error.values[s])), float(np.nanmean(crowns))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("campaign_dir")
    ap.add_argument("--config", default=None, help="the campaign's config (default: the one it recorded)")
    ap.add_argument("--plot", default=None, help="also draw the experiments' errors against their crown shift (PNG)")
    a = ap.parse_args(argv)
    config = a.config
    if config is None:
        with open(os.path.join(a.campaign_dir, "campaign.json")) as f:
            config = json.load(f)["config"]
    c = load(config)
    pairs = {p.name: p for p in c.pairs if p.orchard}
    rows = {}
    for r in runs(c):
        if r.instance != "canopies" or r.pair not in pairs:
            continue
        csv = runner.run_path(a.campaign_dir, r, "csv")
        if not os.path.exists(csv):
            continue
        shift = crown_shift(a.campaign_dir, pairs[r.pair])
        e = errors_after_settling(csv, shift)
        if e is not None:
            rows.setdefault((r.pair, r.trajectory, r.noise), (float(np.hypot(*shift)), []))[1].append(e)
    if not rows:
        raise SystemExit(f"{a.campaign_dir}: no finished canopies runs of synthetic pairs")
    table = pd.DataFrame([(p, t, n, d, np.mean([e[0] for e in es]), np.mean([e[1] for e in es]))
                          for (p, t, n), (d, es) in rows.items()],
                         columns=["pair", "trajectory", "noise", "crown_shift_m", "trunks_frame_m", "crowns_frame_m"])
    pd.set_option("display.width", 200)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    print(f"\n{len(table)} experiments; error after settling, mean (median): trunks' frame "
          f"{table.trunks_frame_m.mean():.3f} ({table.trunks_frame_m.median():.3f}) m, crowns' frame "
          f"{table.crowns_frame_m.mean():.3f} ({table.crowns_frame_m.median():.3f}) m; "
          f"|crown shift| mean {table.crown_shift_m.mean():.3f} m (the floor of the trunks' frame mean)")
    if a.plot:
        atomic.write(a.plot, lambda tmp: plot(table, tmp))
    return 0


def plot(table, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 5))
    top = max(0.3, table.crown_shift_m.max() * 1.6)
    ax.plot([0, top], [0, top], color="0.6", lw=1, label="error = crown shift (a filter exact on the crowns)")
    ax.scatter(table.crown_shift_m, table.trunks_frame_m.clip(upper=top), s=22, label="trunks' frame (the truth)")
    ax.scatter(table.crown_shift_m, table.crowns_frame_m.clip(upper=top), s=22, marker="x",
               label="crowns' frame (the filter's own)")
    floor = table.crown_shift_m.mean()
    ax.axhline(floor, color="C3", ls="--", lw=1, label=f"mean crown shift {floor:.3f} m: the floor of the mean")
    ax.set_xlim(0, table.crown_shift_m.max() * 1.1)
    ax.set_ylim(0, top)
    ax.set_xlabel("|crown shift| between the map's flight and the tracking flight (m)")
    ax.set_ylabel(f"error after settling (m; clipped at {top:.2f})")
    ax.set_title(f"{len(table)} experiments, canopies: means {table.trunks_frame_m.mean():.3f} m (trunks), "
                 f"{table.crowns_frame_m.mean():.3f} m (crowns)", fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, format="png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
