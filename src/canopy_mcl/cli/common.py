"""Shared bits of the command-line tools: reading images, reporting errors the same way."""
import os
import sys

import cv2


class ToolError(Exception):
    """A problem with the user's input: printed as 'TOOL: error: ...', exit status 2."""


def read_bgr(path):
    if not os.path.isfile(path):
        raise ToolError(f"{path}: no such file")
    img = cv2.imread(path, cv2.IMREAD_COLOR)
    if img is None or img.size == 0:
        raise ToolError(f"{path}: not a readable image (OpenCV could not decode it)")
    return img


def write_image(path, img):
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    if not cv2.imwrite(path, img):
        raise ToolError(f"{path}: could not write (unknown extension or no permission?)")


def run(tool, main, argv=None):
    """Run main(argv); turn expected failures into a message and a non-zero exit status."""
    try:
        return main(argv)
    except ToolError as e:
        print(f"{tool}: error: {e}", file=sys.stderr)
        return 2
    except (ValueError, OSError) as e:  # the C++ core's invalid_argument / runtime_error
        print(f"{tool}: error: {e}", file=sys.stderr)
        return 2
