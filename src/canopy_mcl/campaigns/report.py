"""A campaign's results as the paper's tables (6-9) and figures (5).

One experiment is a (pair, trajectory, noise) of the campaign; its metrics per instance are
computed over its finished repetitions from their per-step CSVs, exactly as run_experiment
computes them. Tables, two per noise setting (Table 6 is the noise-free one; Tables 7-9 vary
the noise): a row per experiment, canopies and trunks side by side; the paper's metrics, then
the errors after settling and the confidence flag. With several noise settings,
also a table of the means per noise setting. Figures: per experiment, each repetition's error
and the mean +- std over repetitions (as Figure 5).
"""
import csv
import os
from dataclasses import dataclass

import numpy as np

from canopy_mcl.experiments import metrics
from canopy_mcl.campaigns.runner import FAILED_DIR, run_path, run_summary
from canopy_mcl.campaigns.config import Campaign, CampaignError, runs
from canopy_mcl.experiments.runner import read_repetition_csv

# The experiment tables' metrics (final error only in the CSV: the paper's tables have none).
COLUMNS = [(label.strip(), key, fmt) for label, key, fmt in metrics.TABLE_METRICS if key != "final_error"]
# Printed as two tables a noise setting (canopies and trunks side by side, one table would be 23
# columns wide): the paper's metrics, then the error of the pose a robot uses and the flag.
PAPER_COLUMNS = [c for c in COLUMNS if c[1] in ("convergence_rate", "in_band_rate", "settling_time", "uncertainty",
                                                 "variance", "valid_scan_rate")]
POSE_COLUMNS = [c for c in COLUMNS if c not in PAPER_COLUMNS]


@dataclass
class Experiment:
    pair: str
    trajectory: str
    noise: str
    metrics: dict                # instance -> Metrics (None: no finished repetition)
    repetitions: dict            # instance -> (finished, planned)
    results: dict                # instance -> [RepetitionResult]


def collect(c: Campaign, out_dir):
    """The campaign's experiments, in config order, from the runs finished so far. A finished
    run whose CSV does not hold the steps its summary counts (cut, edited) is not used:
    CampaignError names such runs."""
    by_key, damaged = {}, []
    for r in runs(c):
        key = (r.pair, r.trajectory, r.noise)
        e = by_key.setdefault(key, Experiment(*key, metrics={}, repetitions={}, results={}))
        done, planned = e.repetitions.get(r.instance, (0, 0))
        path = run_path(out_dir, r, "csv")
        summary = run_summary(out_dir, r)
        result = None
        if summary is not None and os.path.exists(path):
            try:
                result = read_repetition_csv(path, r.instance, r.repetition, r.seed)
            except (ValueError, KeyError, AttributeError):   # pandas: cut mid-row, or columns missing
                pass
            if result is None or len(result.run.times) != summary["steps"]:
                damaged.append(f"{path} ({'unreadable' if result is None else len(result.run.times)} rows, "
                               f"its summary counts {summary['steps']})")
                result = None
        e.repetitions[r.instance] = (done + (result is not None), planned + 1)
        if result is not None:
            e.results.setdefault(r.instance, []).append(result)
    if damaged:
        raise CampaignError(f"{len(damaged)} finished run(s) do not hold the steps they ran: "
                            f"{'; '.join(damaged[:5])}{' ...' if len(damaged) > 5 else ''}. Delete a damaged "
                            "run's .csv and .json and run run_campaign again to redo it")
    for e in by_key.values():
        for instance in c.instances:
            reps = e.results.get(instance, [])
            e.metrics[instance] = metrics.compute([x.as_metrics_input() for x in reps]) if reps else None
    return list(by_key.values())


def markdown_table(experiments, instances, columns=COLUMNS):
    head = ["experiment"] + [f"{label} {i}" for label, _, _ in columns for i in instances]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for e in experiments:
        name = f"{e.pair} / {e.trajectory}"
        missing = [f"{i} {d}/{p}" for i, (d, p) in e.repetitions.items() if d < p]
        if missing:
            name += f" (repetitions: {', '.join(missing)})"
        cells = [metrics.format_value(e.metrics.get(i), key, fmt) for _, key, fmt in columns for i in instances]
        lines.append("| " + " | ".join([name] + cells) + " |")
    return "\n".join(lines)


def noise_summary(experiments, noises, instances):
    """Means over the experiments of each noise setting (Tables 7-9's view)."""
    head = ["noise"] + [f"{label} {i}" for label, _, _ in COLUMNS[:3] for i in instances]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for n in noises:
        row = [n]
        for _, key, fmt in COLUMNS[:3]:
            for i in instances:
                vals = [getattr(e.metrics[i], key) for e in experiments if e.noise == n and e.metrics.get(i)]
                vals = [v for v in vals if v is not None]
                row.append(fmt.format(np.mean(vals)) if vals else "-")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def comparison(experiments, a="canopies", b="trunks"):
    """How often instance a beats b: (convergence, in-band, settling) wins and the count."""
    both = [e for e in experiments if e.metrics.get(a) and e.metrics.get(b)]
    conv = sum(e.metrics[a].convergence_rate >= e.metrics[b].convergence_rate for e in both)
    band = sum(e.metrics[a].in_band_rate >= e.metrics[b].in_band_rate for e in both)
    settle = sum(e.metrics[b].settling_time is None or (e.metrics[a].settling_time is not None and
                 e.metrics[a].settling_time <= e.metrics[b].settling_time) for e in both)
    return conv, band, settle, len(both)


def write_csv(experiments, instances, path):
    tmp = path + ".part"
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["pair", "trajectory", "noise", "instance", "repetitions", "planned"] + [k for _, k, _ in COLUMNS]
                   + ["final_error"])
        for e in experiments:
            for i in instances:
                m, (done, planned) = e.metrics.get(i), e.repetitions.get(i, (0, 0))
                values = [getattr(m, k) if m else None for _, k, _ in COLUMNS] + [m.final_error if m else None]
                w.writerow([e.pair, e.trajectory, e.noise, i, done, planned] + ["" if v is None else v for v in values])
    os.replace(tmp, path)


def write_report(c: Campaign, out_dir, report_dir=None, figures=True, log=print):
    """Tables (Markdown + CSV) and figures into report_dir (default out_dir/report). Returns the
    Markdown text."""
    from canopy_mcl.experiments.plots import plot_errors
    report_dir = report_dir or os.path.join(out_dir, "report")
    os.makedirs(os.path.join(report_dir, "figures"), exist_ok=True)
    experiments = collect(c, out_dir)
    noises = [n.name for n in c.noise]
    parts = [f"# Campaign {c.name}", ""]
    for k, n in enumerate(noises):
        group = [e for e in experiments if e.noise == n]
        parts += [f"## Noise: {n}" + (" (Table 6)" if k == 0 and len(noises) == 1 else ""), "",
                  markdown_table(group, c.instances, PAPER_COLUMNS), "",
                  "Error after settling (of the pose a robot uses: the estimate composed with odometry; the "
                  "held estimate's, as the paper; at filter updates) and the confidence flag:", "",
                  markdown_table(group, c.instances, POSE_COLUMNS), ""]
    if len(noises) > 1:
        parts += ["## Means per noise setting (Tables 7-9)", "", noise_summary(experiments, noises, c.instances), ""]
    if {"canopies", "trunks"} <= set(c.instances):
        conv, band, settle, n = comparison(experiments)
        parts += [f"Canopies at least as good as trunks in {conv}/{n} experiments on convergence rate, "
                  f"{band}/{n} on in-band rate, {settle}/{n} on settling time.", ""]
    failed_dir = os.path.join(out_dir, FAILED_DIR)
    failed = sorted(os.listdir(failed_dir)) if os.path.isdir(failed_dir) else []
    if failed:
        parts += [f"{len(failed)} run(s) failed (details in {failed_dir}); run the campaign again to retry them.", ""]
    text = "\n".join(parts)
    with open(os.path.join(report_dir, "tables.md.part"), "w") as f:
        f.write(text)
    os.replace(os.path.join(report_dir, "tables.md.part"), os.path.join(report_dir, "tables.md"))
    write_csv(experiments, c.instances, os.path.join(report_dir, "experiments.csv"))
    if figures:
        for e in experiments:
            if e.results:
                name = f"{e.pair}__{e.trajectory}__{e.noise}.png"
                plot_errors({i: e.results[i] for i in c.instances if i in e.results},
                            os.path.join(report_dir, "figures", name), title=f"{e.pair} {e.trajectory} ({e.noise})")
    return text, experiments
