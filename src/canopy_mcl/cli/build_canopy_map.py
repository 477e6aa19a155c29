"""build_canopy_map: a map_server map (PREFIX.yaml + PREFIX.pgm) of a top-view orchard image."""
import os
import sys

from canopy_mcl import _core
from canopy_mcl.perception.imagery import read_top_view
from canopy_mcl.cli.common import ToolError, extract_trees, image_tool_parser, run, scale_from, soil_hue_note, write_image
from canopy_mcl.perception.drawing import draw_map_preview


def parser():
    p = image_tool_parser(
        "build_canopy_map",
        "Build the canopy map of a top-view orchard image: canopy outlines occupied "
                    "(a canopy's 3 edge pixels), interiors unknown, background free, as map_server YAML + PGM. The "
                    "map frame is y-up with its origin at the image's bottom-left corner; a GeoTIFF's map "
                    "keeps its place on the Earth in the YAML (georeference: a UTM zone).",
        "output prefix: writes PREFIX.yaml and PREFIX.pgm")
    p.add_argument("--no-preview", action="store_true",
                   help="do not write PREFIX_preview.png (the map's outlines over the image)")
    return p


def main(argv=None):
    args = parser().parse_args(argv)
    view = read_top_view(args.image)
    resolution = scale_from(args, view)
    result = extract_trees(args, view, resolution, need_ground=True)
    geo = view.georeference
    folder = os.path.dirname(os.path.abspath(args.out))
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as e:
        raise ToolError(f"{folder}: cannot make the output folder: {e.strerror or e}") from None
    built = _core.build_canopy_map(result.mask, resolution, args.out, valid=result.valid,
                                   georeference=geo.as_dict() if geo else None)
    img = view.bgr
    print(f"{len(result.canopies)} canopies (trees), {built['canopies']} outlines in the map, {img.shape[1]} x {img.shape[0]} px "
          f"at {resolution:.4g} m/px -> {args.out}.yaml, {args.out}.pgm")
    if geo:
        print(f"georeferenced: the map frame's origin at easting {geo.easting:.2f}, northing {geo.northing:.2f} "
              f"in {geo.crs}, its x axis {geo.yaw:+.4f} rad from grid east (utm -> map)")
    elif view.georeference_note:
        print(f"not georeferenced: {view.georeference_note}")
    if args.mode == "auto":
        print(f"{soil_hue_note(result)}: give the scans' extraction the same (VirtualScanNodelet "
              f"~soil_hue: {'on' if result.soil_hue_used else 'off'})")
    if not args.no_preview:
        try:
            write_image(f"{args.out}_preview.png", draw_map_preview(img, built["image"]))
        except BaseException:   # the map and its preview come together or not at all
            for written in (f"{args.out}.yaml", f"{args.out}.pgm"):
                if os.path.exists(written):
                    os.remove(written)
            raise
        print(f"preview: {args.out}_preview.png")
    return 0


if __name__ == "__main__":
    sys.exit(run("build_canopy_map", main))
