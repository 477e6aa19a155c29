"""run_campaign: every run of a campaign config, in parallel, resumable.

Sweeps image pairs x trajectories x noise settings x instances x repetitions (see
config/campaign_table6.yaml). The config is checked whole before anything runs. Runs go to a
Dask LocalCluster on this machine's cores, or with --scheduler to a Dask distributed cluster
(its workers need this package and the same paths: a shared file system). Each run's result is
written when it finishes; running the command again skips the finished runs and retries the
failed ones. A run over the config's time_limit, or one that crashes, is recorded as failed and
the campaign goes on; the failed runs are listed at the end (exit status 1).
Then: rosrun canopy_mcl report DIR.
"""
import argparse
import os

from canopy_mcl.campaigns import runner as campaign
from canopy_mcl.campaigns.config import CampaignError, load
from canopy_mcl.cli.common import ToolError, tool_parser


def parser():
    p = tool_parser("run_campaign", __doc__)
    p.add_argument("config", help="campaign YAML")
    p.add_argument("--out", required=True, help="campaign folder (created; an earlier run of the same config resumes)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler, e.g. tcp://10.0.0.5:8786 "
                   "(default: a local cluster)")
    p.add_argument("--workers", type=_workers, default=0, help="local worker processes (default: one per core)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _workers(text):
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 0 (one per core) or more, got {text}")
    return value


def main(argv=None):
    args = parser().parse_args(argv)
    try:
        c = load(args.config)
    except CampaignError as e:
        raise ToolError(str(e)) from None
    out = os.path.abspath(args.out)
    claim = campaign.claim_folder(out, args.config)  # noqa: F841 (held until the campaign ends)
    if args.scheduler:
        from distributed import Client
        try:
            connection = Client(args.scheduler, timeout=10)
        except (OSError, TimeoutError) as e:
            raise ToolError(f"--scheduler {args.scheduler}: cannot connect ({e})") from None
    else:
        connection = campaign.local_client(args.workers or None)
    with connection as client:   # closed on leaving, and a local cluster shut down with it
        report = campaign.run_campaign(c, out, client, progress=not args.no_progress)
    ran = report.done + len(report.failed)
    print(f"{report.done} runs done, {len(report.failed)} failed, {report.skipped} done before, "
          f"of {report.total}; {report.seconds:.0f} s"
          + (f", {campaign.runs_per_minute(report):.1f} runs per minute" if ran else ""))
    for run_id, message in report.failed:
        print(f"  failed: {run_id}: {message}")
    if report.failed:
        print(f"run the same command again to retry the {len(report.failed)} failed run(s); "
              f"details in {os.path.join(out, campaign.FAILED_DIR)}")
    print(f"results in {out}; tables and figures: rosrun canopy_mcl report {out}")
    return 1 if report.failed else 0
