"""Shared bits of the command-line tools: reading images and their scale, reporting errors the
same way."""
import argparse
import os
import sys

import cv2

from canopy_mcl.perception.imagery import ImageError, TopView, scale_of


class DefaultsHelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an option's default where it has one: not '(default: None)' after an option whose
    help says what happens without it, nor after a required one or a flag."""

    def _get_help_string(self, action):
        if action.default is None or action.required or action.default is False or "(default" in (action.help or ""):
            return action.help
        return super()._get_help_string(action)


class ToolError(Exception):
    """A problem with the user's input: printed as 'TOOL: error: ...', exit status 2."""


def add_scale_args(p, what="the image", georeferenced="a GeoTIFF's"):
    p.add_argument("--resolution", type=float, default=None, metavar="M_PER_PX",
                   help=f"metres per pixel of {what} (default: read from {georeferenced} georeference)")
    p.add_argument("--row-spacing", type=float, default=None, metavar="M",
                   help="instead of --resolution for an image without georeference: the orchard's row "
                        "spacing measured on the ground (with --tree-spacing); the scale is calibrated "
                        "from the trees found")
    p.add_argument("--tree-spacing", type=float, default=None, metavar="M",
                   help="the distance between trees in a row, measured on the ground (with --row-spacing)")


def scale_from(args, view: TopView, log=print):
    """Metres per pixel of `view`: --resolution, else calibrated from --row-spacing and
    --tree-spacing, else the file's georeference; printed with how it was found."""
    try:
        resolution, how = scale_of(view, args.resolution, args.row_spacing, args.tree_spacing)
    except ImageError as e:
        raise ToolError(str(e)) from None
    if how != "given":
        log(f"resolution {resolution:.4g} m/px {how}")
    return resolution


def check_output(path, inputs=(), extensions=(".png", ".pgm", ".tif", ".tiff", ".jpg", ".jpeg", ".bmp")):
    """Refuses an output that would replace an input or that OpenCV cannot write, before any work."""
    if os.path.lexists(path) and not os.path.isfile(path):   # a FIFO would block the write
        raise ToolError(f"{path}: exists and is not a regular file; give another --out")
    out = os.path.realpath(path)
    for i in inputs:
        if os.path.exists(i) and os.path.realpath(i) == out:
            raise ToolError(f"{path}: is the input image; give another --out")
    if not str(path).lower().endswith(extensions):
        raise ToolError(f"{path}: unknown image extension (use one of {', '.join(extensions)})")


def write_image(path, img):
    """The image, whole or not at all (atomic.write_bytes); ToolError names the path and why."""
    from canopy_mcl import atomic
    ok, data = cv2.imencode(os.path.splitext(str(path))[1] or ".png", img)
    if not ok:
        raise ToolError(f"{path}: OpenCV cannot encode an image of this extension")
    try:
        atomic.write_bytes(path, data.tobytes())
    except OSError as e:
        raise ToolError(f"{path}: cannot write: {e.strerror or e}") from None


def tool_parser(prog, doc):
    """A tool's parser, its help the module's docstring as written."""
    return argparse.ArgumentParser(prog=prog, description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)


def image_tool_parser(prog, description, out_help):
    """The parser of a tool that extracts a top-view image's canopies: the image, its scale,
    --out and the extraction's options."""
    p = argparse.ArgumentParser(prog=prog, description=description, formatter_class=DefaultsHelpFormatter)
    p.add_argument("image", help="top-view image (GeoTIFF, or any format OpenCV reads: JPEG, PNG...)")
    p.add_argument("--out", required=True, help=out_help)
    add_scale_args(p)
    add_extraction_args(p)
    return p


def add_extraction_args(p):
    """The canopy extraction's options, as build_canopy_map and extract_canopies take them."""
    p.add_argument("--mode", choices=("auto", "paper"), default="auto",
                   help="auto adapts to the image (soil, grass, shadows, dense groves) and splits touching "
                        "crowns into trees; paper is the published fixed HSV band")
    p.add_argument("--separate-crowns", action="store_true",
                   help="paper mode: split touching crowns (dense groves): one canopy per crown (auto mode "
                        "always does)")
    add_soil_hue_arg(p)


def add_soil_hue_arg(p):
    p.add_argument("--soil-hue", choices=("auto", "on", "off"), default="auto",
                   help="auto mode: leave out soil-coloured pixels (red-orange-brown, saturated) whatever "
                        "the vegetation index says; auto decides by the image's colourfulness. For images "
                        "tracked on a map, give the map's decision (this tool prints it)")


def soil_hue_note(result):
    return f"soil-hue rule {'on' if result.soil_hue_used else 'off'}"


def extract_trees(args, view: TopView, resolution, need_ground=False):
    """The core's extraction of `view` with the tools' mode options; an image without canopies
    (or, with need_ground, all canopy) refused, naming it, its valid area and the count."""
    from canopy_mcl import _core
    from canopy_mcl.experiments.scene import check_extraction
    result = _core.extract_canopies(view.bgr, resolution, mode=args.mode,
                                    separate_touching=args.separate_crowns, valid=view.valid,
                                    soil_hue=getattr(args, "soil_hue", "auto"))
    check_extraction(result, view.path, resolution, need_ground)
    return result


def run(tool, main, argv=None):
    """Run main(argv); turn expected failures into a message and a non-zero exit status."""
    try:
        return main(argv)
    except ToolError as e:
        print(f"{tool}: error: {e}", file=sys.stderr)
        return 2
    except (ValueError, OSError, RuntimeError) as e:  # bad input, files, requests the core cannot meet
        print(f"{tool}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:   # Ctrl-C: what is complete stays (outputs are written whole or not at all)
        print(f"{tool}: interrupted", file=sys.stderr)
        return 130
