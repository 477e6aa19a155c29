"""extract_canopies: the trees of a top-view image as a mask (paper Algorithm 1 or the adaptive mode)."""
import sys

from canopy_mcl.perception.imagery import read_top_view
from canopy_mcl.perception.two_flights import COLOURS
from canopy_mcl.cli.common import (ToolError, check_output, extract_trees, image_tool_parser, run, scale_from,
                                   soil_hue_note, write_image)


def parser():
    p = image_tool_parser(
        "extract_canopies",
        "Extract the canopies of a top-view orchard image and write a mask (255 = canopy): "
        "by default the trees' crowns, one connected component per tree (count them), or "
        "with --canopy-area the whole canopy area as the map uses it.",
        "mask file to write (PNG)")
    p.add_argument("--canopy-area", action="store_true",
                   help="write the canopy area (merged crowns, as in the map) instead of one blob per tree")
    p.add_argument("--reference", metavar="MAP_IMAGE",
                   help="a later flight's image extracted as this map image was (auto mode): registered onto "
                        "it, with its soil-hue decision and, where that agrees better with the map's canopies, "
                        "its colours; the mask is then written on the map image's pixels")
    p.add_argument("--registration", choices=("auto", "none"), default="auto",
                   help="with --reference: features + RANSAC, or none (the images are already aligned)")
    p.add_argument("--colours", choices=COLOURS, default="auto",
                   help="with --reference: the image's colours matched to the map image's, its own, or "
                        "auto (matched where the canopies then agree better with the map's)")
    p.add_argument("--calibration-out", metavar="FILE.yaml",
                   help="with --reference: write the colour calibration chosen, for the live path "
                        "(VirtualScanNodelet ~colour_calibration, localization.launch colour_calibration:=)")
    return p


def main(argv=None):
    args = parser().parse_args(argv)
    if args.calibration_out and not args.reference:
        raise ToolError("--calibration-out needs --reference MAP_IMAGE (the image to calibrate to)")
    inputs = [args.image] + ([args.reference] if args.reference else [])
    check_output(args.out, inputs)
    if args.calibration_out:
        check_output(args.calibration_out, inputs + [args.out], extensions=(".yaml", ".yml"))
    view = read_top_view(args.image)
    if args.reference:
        result = extract_like_reference(args, view)
    else:
        result = extract_trees(args, view, scale_from(args, view))
    write_image(args.out, result.mask if args.canopy_area else result.trees)
    how = (f"vegetation index threshold {result.vegetation_threshold:.0f}, crown radius "
           f"{result.crown_radius_m:.2f} m, {soil_hue_note(result)}" if args.mode == "auto" else "green band")
    print(f"{len(result.canopies)} canopies in a valid area of {result.valid_area_m2:.0f} m^2 ({args.mode} "
          f"mode: {how}; min area {result.min_area_used_m2:.2f} m^2) -> {args.out}")
    return 0


def extract_like_reference(args, view):
    """The image extracted as --reference was (two_flights), on the reference's pixels, at the
    reference's scale (--resolution, else its georeference)."""
    from canopy_mcl import _core
    from canopy_mcl.experiments.scene import check_extraction
    from canopy_mcl.perception.two_flights import align, extract_like_map, write_calibration
    if args.mode != "auto":
        raise ToolError("--reference calibrates auto mode's extraction: drop --mode paper")
    reference = read_top_view(args.reference)
    resolution = scale_from(args, reference)
    map_ex = _core.extract_canopies(reference.bgr, resolution, valid=reference.valid)
    check_extraction(map_ex, reference.path, resolution, need_ground=False)
    aligned = align(reference.bgr, view.bgr, view.valid, args.registration)
    result, calibration = extract_like_map(map_ex, reference.bgr, aligned, resolution, args.colours)
    check_extraction(result, view.path, resolution, need_ground=False)
    how = "registered" if args.registration == "auto" else "taken as aligned"
    print(f"on {args.reference}'s pixels ({how}): {calibration}")
    if args.calibration_out:
        write_calibration(args.calibration_out, calibration, args.reference)
        print(f"colour calibration -> {args.calibration_out}")
    return result


if __name__ == "__main__":
    sys.exit(run("extract_canopies", main))
