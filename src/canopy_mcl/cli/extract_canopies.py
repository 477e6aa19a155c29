"""extract_canopies: canopy mask of a top-view image (paper Algorithm 1 or the adaptive mode)."""
import argparse
import sys

from canopy_mcl import _core
from canopy_mcl.cli.common import read_bgr, run, write_image

PAPER_RESOLUTION = 0.026


def parser():
    p = argparse.ArgumentParser(
        prog="extract_canopies",
        description="Extract the canopies of a top-view orchard image and write the filled "
                    "canopy mask (255 = canopy).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("image", help="top-view image (any format OpenCV reads: JPEG, PNG, TIFF...)")
    p.add_argument("--out", required=True, help="mask file to write (PNG)")
    p.add_argument("--resolution", type=float, default=None,
                   help=f"metres per pixel (default: the paper's {PAPER_RESOLUTION}, i.e. an 80 m "
                        "altitude; area thresholds are in m^2, so set it for your images)")
    p.add_argument("--mode", choices=("auto", "paper"), default="auto",
                   help="auto adapts to the image (grass, shadows, exposure); paper is the "
                        "published fixed HSV band")
    p.add_argument("--separate-crowns", action="store_true",
                   help="split touching crowns (dense groves): one canopy per crown")
    return p


def main(argv=None):
    args = parser().parse_args(argv)
    resolution = args.resolution
    if resolution is None:
        resolution = PAPER_RESOLUTION
        print(f"extract_canopies: no --resolution given, assuming {resolution} m/px", file=sys.stderr)
    result = _core.extract_canopies(read_bgr(args.image), resolution, mode=args.mode,
                                    separate_touching=args.separate_crowns)
    write_image(args.out, result["mask"])
    how = (f"dark regions below luminance {result['luminance_threshold']:.0f} (the green band "
           "joined everything)" if result["used_luminance"] else "green band")
    print(f"{len(result['canopies'])} canopies ({args.mode} mode: {how}; min area "
          f"{result['min_area_used_m2']:.2f} m^2) -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(run("extract_canopies", main))
