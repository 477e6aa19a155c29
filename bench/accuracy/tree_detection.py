#!/usr/bin/python3
"""Tree detection on every labelled parcel of ../shared/data/real, scored by docs/perception.md's
rule, and settings chosen by cross-validation over folds of parcels.

    python3 bench/accuracy/tree_detection.py OUT [--parcels all|N,N,...] [--jobs 2]
    python3 bench/accuracy/tree_detection.py OUT --grid seed_separation=0.8,1.0,1.2 --folds 5

Without --grid: the extractor's defaults on each parcel (precision, recall, F1) and the totals
over all crowns. With --grid NAME=V1,V2,... (any of extract_canopies' auto-mode options, several
--grid for their combinations): the parcels are dealt into --folds folds (a fixed shuffle,
--seed); for each fold the combination with the best F1 over the other folds is chosen and scored
on the held-out fold. Reported: the held-out folds' totals (the figure to quote), the choice per
fold, and the fitted totals beside them. Writes OUT/tree_detection.md, OUT/parcels.csv and
OUT/tree_detection.png (F1 per parcel)."""
import argparse
import concurrent.futures
import glob
import itertools
import os
import re
import sys

import numpy as np

REAL = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "shared", "data", "real")
LABELS = os.path.join(REAL, "olive_puglia_labels")


def labelled_parcels():
    """The Puglia parcels that have labels, by number."""
    found = [int(m.group(1)) for p in glob.glob(os.path.join(LABELS, "olive_puglia_*.txt"))
             if (m := re.search(r"olive_puglia_(\d+)\.txt$", p))]
    return sorted(n for n in found if os.path.exists(os.path.join(REAL, f"olive_puglia_{n}.tif")))


def score_parcel(job):
    """(parcel, setting index, true positives, detections, crowns) of one extraction."""
    parcel, index, options = job
    from canopy_mcl import _core
    from canopy_mcl.perception.evaluation import score_trees, yolo_polygons
    from canopy_mcl.perception.imagery import read_top_view
    view = read_top_view(os.path.join(REAL, f"olive_puglia_{parcel}.tif"))
    h, w = view.bgr.shape[:2]
    polygons = yolo_polygons(os.path.join(LABELS, f"olive_puglia_{parcel}.txt"), w, h)
    trees = _core.extract_canopies(view.bgr, view.resolution, valid=view.valid, options=options).trees
    s = score_trees(trees, polygons, view.resolution)
    return parcel, index, s.true_positives, s.detections, s.truths


def f1(tp, det, truth):
    p, r = (tp / det if det else 0.0), (tp / truth if truth else 0.0)
    return p, r, (2 * p * r / (p + r) if p + r else 0.0)


def totals(counts, parcels):
    tp, det, truth = (sum(counts[p][k] for p in parcels) for k in range(3))
    return f1(tp, det, truth), truth


def parse_grid(items):
    """[{option: value}] of every combination of the --grid options ([{}] without any)."""
    axes = []
    for item in items:
        name, _, values = item.partition("=")
        if not name or not values:
            sys.exit(f"tree_detection: --grid {item!r}: expected NAME=V1,V2,...")
        try:
            axes.append([(name, float(v)) for v in values.split(",")])
        except ValueError:
            sys.exit(f"tree_detection: --grid {item!r}: the values must be numbers")
    return [dict(c) for c in itertools.product(*axes)] if axes else [{}]


def folds_of(parcels, k, seed):
    order = np.random.default_rng(seed).permutation(parcels)
    return [sorted(int(p) for p in order[i::k]) for i in range(k)]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("--parcels", default="all", help="all, or parcel numbers N,N,...")
    ap.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2,...")
    ap.add_argument("--folds", type=int, default=5)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    if not os.path.isdir(LABELS):
        sys.exit(f"tree_detection: no labelled parcels at {LABELS}")
    parcels = labelled_parcels() if args.parcels == "all" else [int(n) for n in args.parcels.split(",")]
    settings = parse_grid(args.grid)
    if len(settings) > 1 and not 2 <= args.folds <= len(parcels):
        sys.exit(f"tree_detection: --folds must be from 2 to the {len(parcels)} parcels")
    jobs = [(p, i, s) for i, s in enumerate(settings) for p in parcels]
    counts = [dict() for _ in settings]   # per setting: parcel -> (tp, detections, crowns)
    with concurrent.futures.ProcessPoolExecutor(args.jobs) as pool:
        for done, (parcel, i, tp, det, truth) in enumerate(pool.map(score_parcel, jobs), start=1):
            counts[i][parcel] = (tp, det, truth)
            print(f"  {done}/{len(jobs)}: parcel {parcel} {settings[i] or 'defaults'}: F1 {f1(tp, det, truth)[2]:.3f}",
                  flush=True)
    os.makedirs(args.out, exist_ok=True)
    lines = write_parcels(args.out, parcels, counts[0] if len(settings) == 1 else None)
    if len(settings) > 1:
        lines += cross_validation(parcels, settings, counts, args.folds, args.seed)
    with open(os.path.join(args.out, "tree_detection.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


def write_parcels(out, parcels, counts):
    """The per-parcel table, CSV and picture of a single setting (nothing for a grid)."""
    if counts is None:
        return []
    rows = ["| parcel | crowns | precision | recall | F1 |", "| --- | --- | --- | --- | --- |"]
    with open(os.path.join(out, "parcels.csv"), "w") as f:
        f.write("parcel,crowns,true_positives,detections,precision,recall,f1\n")
        for p in parcels:
            tp, det, truth = counts[p]
            pr, rc, score = f1(tp, det, truth)
            rows.append(f"| olive_puglia_{p} | {truth} | {pr:.3f} | {rc:.3f} | {score:.3f} |")
            f.write(f"{p},{truth},{tp},{det},{pr:.4f},{rc:.4f},{score:.4f}\n")
    (pr, rc, score), truth = totals(counts, parcels)
    scores = [f1(*counts[p])[2] for p in parcels]
    rows.append(f"| **all {len(parcels)}** | {truth} | **{pr:.3f}** | **{rc:.3f}** | **{score:.3f}** |")
    rows += ["", f"Parcels with F1 >= 0.9: {sum(s >= 0.9 for s in scores)} of {len(parcels)}; the worst "
             f"{min(scores):.3f} (olive_puglia_{parcels[int(np.argmin(scores))]})."]
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    order = np.argsort(scores)
    fig, ax = plt.subplots(figsize=(10, 3.5))
    ax.bar(range(len(parcels)), np.array(scores)[order], color="tab:green")
    ax.set_xticks(range(len(parcels)), [str(parcels[i]) for i in order], rotation=90, fontsize=7)
    ax.axhline(0.9, color="grey", lw=0.8, ls="--")
    ax.set(ylim=(0, 1), ylabel="F1", xlabel="parcel (olive_puglia_N)", title="Tree detection per labelled parcel")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "tree_detection.png"), dpi=120)
    plt.close(fig)
    return rows


def cross_validation(parcels, settings, counts, k, seed):
    """Held-out folds' totals, each fold's setting chosen on the other folds."""
    held_out = {}
    rows = ["| fold | parcels | chosen | fitted F1 (other folds) | held-out F1 |", "| --- | --- | --- | --- | --- |"]
    for i, fold in enumerate(folds_of(parcels, k, seed), start=1):
        train = [p for p in parcels if p not in fold]
        fitted = [totals(c, train)[0][2] for c in counts]
        best = int(np.argmax(fitted))
        for p in fold:
            held_out[p] = counts[best][p]
        rows.append(f"| {i} | {', '.join(map(str, fold))} | {settings[best]} | {fitted[best]:.3f} | "
                    f"{totals(counts[best], fold)[0][2]:.3f} |")
    (pr, rc, score), truth = totals(held_out, parcels)
    best_all = max(range(len(settings)), key=lambda i: totals(counts[i], parcels)[0][2])
    rows += ["", f"Held-out folds, all {len(parcels)} parcels ({truth} crowns): precision {pr:.3f}, recall {rc:.3f}, "
             f"F1 **{score:.3f}**; fitted on all: {settings[best_all]}, F1 {totals(counts[best_all], parcels)[0][2]:.3f}."]
    return rows


if __name__ == "__main__":
    main()
