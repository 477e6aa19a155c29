"""extract_canopies: the trees of a top-view image as a mask (paper Algorithm 1 or the adaptive mode)."""
import sys

from canopy_mcl.perception.imagery import read_top_view
from canopy_mcl.cli.common import (check_output, extract_trees, image_tool_parser, run, scale_from, soil_hue_note,
                                   write_image)


def parser():
    p = image_tool_parser(
        "extract_canopies",
        "Extract the canopies of a top-view orchard image and write a mask (255 = canopy): "
        "by default the trees' crowns, one connected component per tree (count them), or "
        "with --canopy-area the whole canopy area as the map uses it.",
        "mask file to write (PNG)")
    p.add_argument("--canopy-area", action="store_true",
                   help="write the canopy area (merged crowns, as in the map) instead of one blob per tree")
    return p


def main(argv=None):
    args = parser().parse_args(argv)
    check_output(args.out, [args.image])
    view = read_top_view(args.image)
    resolution = scale_from(args, view)
    result = extract_trees(args, view, resolution)
    write_image(args.out, result["mask"] if args.canopy_area else result["trees"])
    how = (f"vegetation index threshold {result['vegetation_threshold']:.0f}, crown radius "
           f"{result['crown_radius_m']:.2f} m, {soil_hue_note(result)}" if args.mode == "auto" else "green band")
    print(f"{len(result['canopies'])} canopies in a valid area of {result['valid_area_m2']:.0f} m^2 ({args.mode} "
          f"mode: {how}; min area {result['min_area_used_m2']:.2f} m^2) -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(run("extract_canopies", main))
