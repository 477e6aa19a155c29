"""synthesize_orchard: make a synthetic orchard data set (top-view snapshots + ground truth)."""
import argparse
import os
import sys
import time

from canopy_mcl.cli.common import DefaultsHelpFormatter
from canopy_mcl.synthetic import (MAP_RESOLUTION, STREAM_RESOLUTION, DatasetRequest, OrchardSpec,
                                  Vehicle, write_dataset)


def _vehicle(text):
    try:
        parts = [float(p) for p in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) not in (2, 3):
        raise argparse.ArgumentTypeError(f"expected X,Y or X,Y,YAW (metres, radians), got {text!r}")
    return Vehicle(*parts)


def _positive(kind):
    def parse(text):
        value = kind(text)
        if value <= 0:
            raise argparse.ArgumentTypeError(f"must be positive, got {text}")
        return value
    return parse


def parser():
    d = OrchardSpec()
    p = argparse.ArgumentParser(
        prog="synthesize_orchard",
        description="Synthesize a top-view orchard: K UAV snapshots of the same block at "
                    "different hours and seasons, with canopy masks and ground truth "
                    "(ground_truth.yaml). Deterministic for a given seed.",
        formatter_class=DefaultsHelpFormatter)
    p.add_argument("--out", required=True, help="output folder (created if missing)")
    p.add_argument("--seed", type=int, default=1, help="random seed: same seed, same orchard")
    p.add_argument("--snapshots", type=_positive(int), default=4,
                   help="number of snapshots K (the first is the reference camera pose)")
    p.add_argument("--resolution", type=_positive(float), default=MAP_RESOLUTION,
                   help=f"metres per pixel: {MAP_RESOLUTION} is the paper's map altitude, "
                        f"{STREAM_RESOLUTION} its low-altitude stream")
    p.add_argument("--rows", type=_positive(int), default=d.rows, help="tree lines")
    p.add_argument("--trees", type=_positive(int), default=d.trees_per_row, help="trees per line")
    p.add_argument("--row-spacing", type=_positive(float), default=d.row_spacing, help="m")
    p.add_argument("--tree-spacing", type=_positive(float), default=d.tree_spacing, help="m")
    p.add_argument("--canopy-radius", type=_positive(float), default=d.canopy_radius,
                   help="m, mean radius of a mature crown (std %.2f m); above half the tree spacing "
                        "the crowns of a line merge into a hedgerow" % d.canopy_radius_std)
    p.add_argument("--headland", type=float, default=d.headland, help="m of open ground around the block")
    p.add_argument("--row-angle", type=float, default=None,
                   help="row direction in degrees from the image x axis (default: drawn from the seed)")
    p.add_argument("--missing-rate", type=float, default=d.missing_rate,
                   help="fraction of planting positions without a mature tree")
    p.add_argument("--ground-cover", choices=("soil", "grass"), default=d.ground_cover,
                   help="bare soil between rows (the paper's orchard) or green grass cover")
    p.add_argument("--vehicle", type=_vehicle, default=None, metavar="X,Y[,YAW]",
                   help="draw the ground vehicle with its purple marker at this world pose")
    p.add_argument("--format", choices=("jpg", "png"), default="jpg", help="image file format")
    p.add_argument("--jobs", type=int, default=0, help="parallel workers (0: one per core)")
    p.add_argument("--quiet", action="store_true", help="print only the summary")
    return p


def main(argv=None):
    args = parser().parse_args(argv)
    spec = OrchardSpec(rows=args.rows, trees_per_row=args.trees, row_spacing=args.row_spacing,
                       tree_spacing=args.tree_spacing, canopy_radius=args.canopy_radius,
                       headland=args.headland,
                       row_angle_deg=args.row_angle, missing_rate=args.missing_rate,
                       ground_cover=args.ground_cover)
    req = DatasetRequest(out_dir=args.out, seed=args.seed, snapshots=args.snapshots,
                         resolution=args.resolution, spec=spec, vehicle=args.vehicle,
                         image_format=args.format, jobs=args.jobs)
    t0 = time.perf_counter()
    try:
        gt = write_dataset(req, progress=(lambda s: None) if args.quiet else print)
    except (ValueError, OSError) as e:
        print(f"synthesize_orchard: error: {e}", file=sys.stderr)
        return 2
    seconds = time.perf_counter() - t0
    out = os.path.abspath(args.out)
    w, h = gt["snapshots"][0]["size_px"]
    print(f"synthetic orchard written to {out} in {seconds:.1f} s")
    print(f"  {len(gt['snapshots'])} snapshots, {w} x {h} px at {gt['resolution']} m/px, "
          f"{gt['orchard']['trees']} trees ({len(gt['orchard']['missing'])} positions empty), "
          f"ground cover {gt['orchard']['ground_cover']}")
    for s in gt["snapshots"]:
        print(f"  {s['image']:<18} {s['season']:<6} {s['hour']:5.1f} h, sun elevation "
              f"{s['sun_elevation_deg']:4.1f} deg, mask {s['canopy_mask']}")
    print(f"  ground truth: {os.path.join(out, 'ground_truth.yaml')}")
    print(f"  overview:     {os.path.join(out, 'overview.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
