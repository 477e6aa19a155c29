"""report: a campaign's tables (as the paper's Tables 6-9) and figures (as its Figure 5).

Reads the campaign folder run_campaign wrote (whatever has finished so far) and writes, into
DIR/report (or --out): tables.md (two tables per noise setting, canopies and trunks side by side: the paper's
metrics, then the pose error and the confidence flag),
experiments.csv (the same, one row per experiment and instance) and figures/PAIR__TRAJECTORY__NOISE.png
(each repetition's pose error and the mean +- std). Prints the tables.
"""
import json
import os

from canopy_mcl.campaigns.config import CampaignError, load
from canopy_mcl.cli.common import ToolError, tool_parser
from canopy_mcl.campaigns.report import write_report


def parser():
    p = tool_parser("report", __doc__)
    p.add_argument("campaign_dir", help="the folder given to run_campaign --out")
    p.add_argument("--out", help="report folder (default: CAMPAIGN_DIR/report)")
    p.add_argument("--no-figures", action="store_true")
    return p


def main(argv=None):
    args = parser().parse_args(argv)
    config = os.path.join(args.campaign_dir, "campaign.yaml")
    if not os.path.isfile(config):
        raise ToolError(f"{args.campaign_dir}: not a campaign folder (no campaign.yaml; run run_campaign first)")
    base_dir = None
    info = os.path.join(args.campaign_dir, "campaign.json")
    if os.path.isfile(info):   # relative image paths start at the original config's folder
        with open(info) as f:
            base_dir = json.load(f).get("base_dir")
    try:
        c = load(config, base_dir)
    except CampaignError as e:
        raise ToolError(str(e)) from None
    out = os.path.abspath(args.out or os.path.join(args.campaign_dir, "report"))
    text, experiments = write_report(c, args.campaign_dir, out, figures=not args.no_figures)
    print(text)
    done = sum(1 for e in experiments if e.results)
    print(f"{done} of {len(experiments)} experiments with results -> {os.path.join(out, 'tables.md')}, "
          f"{os.path.join(out, 'experiments.csv')}" + (f", figures in {os.path.join(out, 'figures')}"
                                                        if not args.no_figures else ""))
    return 0
