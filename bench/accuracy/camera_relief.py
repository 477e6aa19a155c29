#!/usr/bin/env python3
"""What projecting a camera's frames onto a plane above the ground buys (the VirtualScanNodelet's
~canopy_height).

For frames of the default flight profile (experiments.camera_flight; smaller frames with
--width) over a tracking image with its crowns raised, each centred on a random free point (the
robot), the frame is resampled onto planes of several heights around the robot (_core.
project_to_ground, the camera front end's step), its canopies extracted there, and the mask
compared (IoU over the cells the camera sees) with the tracking image's own canopy mask: the
outline a map built from that image would hold. Beside it, the orthophoto path's figure: the
same windows cut from the tracking image and extracted alone (what the front end of an
orthophoto stream sees). The robot's points are free, their windows wholly inside the image's
valid area and at least 5 % canopy. Images: the demo orchard (synthetic, generated into OUT), and with
--real the shared real GeoTIFFs named (the map and the tracking image the same image).

    python3 bench/accuracy/camera_relief.py OUT [--frames 25] [--planes 0,1,1.5,2,3] [--real olive_puglia_6,...]

Prints a Markdown table (image, plane, IoU mean and spread over the frames) and writes it, with
camera_relief.png (IoU against the plane's height), under OUT.
"""
import argparse
import os
import sys

import numpy as np

REAL = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "shared", "data", "real")


def iou(a, b, where):
    a, b = a & where, b & where
    return (a & b).sum() / max(1, (a | b).sum())


def images(args):
    """(name, tracking BGR, its canopy mask, its valid area, resolution) of each image measured."""
    import cv2
    from canopy_mcl import _core
    from canopy_mcl.synthetic import DatasetRequest, write_dataset
    gt = write_dataset(DatasetRequest(out_dir=os.path.join(args.out, "orchard"), seed=1, snapshots=2),
                       progress=lambda s: None)
    trk = cv2.imread(os.path.join(args.out, "orchard", gt["snapshots"][1]["image"]))
    ex = _core.extract_canopies(trk, gt["resolution"])
    yield "demo orchard (synthetic)", trk, ex.mask, ex.valid, gt["resolution"]
    from canopy_mcl.perception.imagery import read_top_view
    for name in [n for n in args.real.split(",") if n]:
        path = os.path.join(REAL, name + ".tif")
        if not os.path.exists(path):
            print(f"  {name}: not found at {path}, skipped", file=sys.stderr)
            continue
        view = read_top_view(path)
        ex = _core.extract_canopies(view.bgr, view.resolution, valid=view.valid)
        yield name, view.bgr, ex.mask, ex.valid, view.resolution


def robot_points(mask, valid, res, args, rng):
    """Free points whose whole window is valid and holds some canopy (at least 5 %): where a
    scan sees crowns."""
    import cv2
    k = int(round(args.half / res))
    size = 2 * k + 1
    canopy = cv2.blur((mask > 0).astype(np.float32), (size, size))
    whole = cv2.erode((valid > 0).astype(np.uint8), np.ones((size, size), np.uint8))
    ok = (mask == 0) & (whole > 0) & (canopy >= 0.05)
    ok[:k + 1], ok[-k - 1:], ok[:, :k + 1], ok[:, -k - 1:] = False, False, False, False
    points = np.argwhere(ok)
    return points[rng.choice(len(points), min(args.frames, len(points)), replace=False)]


def measure(name, bgr, mask, valid, res, args):
    """{plane: [IoU per frame]} and the orthophoto windows' [IoU per frame]."""
    from canopy_mcl import _core
    from canopy_mcl.experiments.camera_flight import FlightProfile, flight_frames, render_frame, top_view_world
    profile = FlightProfile(width_px=args.width, height_px=args.width * 9 // 16)
    camera = profile.camera()
    renderer = _core.ViewRenderer(camera)
    world = top_view_world(bgr, mask, res, profile)
    rng = np.random.default_rng(args.seed)
    h, w = mask.shape
    planes = [float(p) for p in args.planes.split(",")]
    found = {p: [] for p in planes}
    ortho = []
    for i, (row, col) in enumerate(robot_points(mask, valid, res, args, rng)):
        x, y = (col + 0.5) * res, (h - row - 0.5) * res
        frame = flight_frames(np.array([[x, y, 0.0]] * 31), 30, profile.with_(seed=args.seed + i, dropped_frames=0))[0]
        view = render_frame(renderer, world, frame)
        for p in planes:
            g = _core.project_to_ground(view, camera, frame.pose, (x, y), args.half, res, p)
            n = g.image.shape[0]
            c0, r0 = int(round(g.corner[0] / res - 0.5)), int(round(h - g.corner[1] / res - 0.5))
            truth = mask[r0:r0 + n, c0:c0 + n] > 0
            seen = (g.valid > 0)[:truth.shape[0], :truth.shape[1]]
            got = _core.extract_canopies(g.image, res, valid=g.valid).mask[:truth.shape[0], :truth.shape[1]] > 0
            found[p].append(iou(got, truth, seen))
        k = int(round(args.half / res))
        window = bgr[row - k:row + k + 1, col - k:col + k + 1]
        got = _core.extract_canopies(window, res).mask > 0
        ortho.append(iou(got, mask[row - k:row + k + 1, col - k:col + k + 1] > 0, np.ones_like(got)))
    return found, ortho


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out")
    p.add_argument("--frames", type=int, default=25)
    p.add_argument("--planes", default="0,1,1.5,2,3")
    p.add_argument("--width", type=int, default=960, help="frame width, px (the default profile's field of view)")
    p.add_argument("--half", type=float, default=7.5, help="m each side of the robot: the scan's reach and a margin")
    p.add_argument("--real", default="", help="shared real GeoTIFFs (names without .tif)")
    p.add_argument("--seed", type=int, default=3)
    args = p.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    rows = ["| image | canopy mask from | IoU with the map image's mask (mean +- std over the frames) |",
            "| --- | --- | --- |"]
    curves = {}
    for name, bgr, mask, valid, res in images(args):
        found, ortho = measure(name, bgr, mask, valid, res, args)
        for plane, values in found.items():
            rows.append(f"| {name} | camera frames on the plane {plane:g} m up | {np.mean(values):.3f} +- {np.std(values):.3f} |")
        rows.append(f"| {name} | orthophoto windows (no camera) | {np.mean(ortho):.3f} +- {np.std(ortho):.3f} |")
        curves[name] = (list(found), [np.mean(v) for v in found.values()], np.mean(ortho))
        print("\n".join(rows[-len(found) - 1:]), flush=True)
    table = "\n".join(rows)
    with open(os.path.join(args.out, "camera_relief.md"), "w") as f:
        f.write(table + "\n")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, (planes, means, ortho) in curves.items():
        line, = ax.plot(planes, means, "o-", label=f"{name}: camera")
        ax.axhline(ortho, color=line.get_color(), ls="--", lw=1, label=f"{name}: orthophoto windows")
    ax.set_xlabel("plane the frames are resampled onto (m above the ground)")
    ax.set_ylabel("canopy-mask IoU with the map image's")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "camera_relief.png"), dpi=120)
    print(f"\n{table}\n\nwritten: {os.path.join(args.out, 'camera_relief.md')}, camera_relief.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
