"""Pictures of experiments: the trajectory on the map image (paper Figure 3) and the pose error
of each repetition with the mean +- std over repetitions (paper Figure 5)."""
import warnings

import numpy as np

from canopy_mcl.frames import world_to_pixel


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_trajectory(scene, trajectory, path):
    plt = _pyplot()
    img = scene.preview[:, :, ::-1]
    s = scene.preview_scale
    px = world_to_pixel(trajectory.poses[:, :2], scene.resolution, scene.shape[0]) * s
    fig, ax = plt.subplots(figsize=(9, 9 * img.shape[0] / img.shape[1]), dpi=110)
    ax.imshow(img)
    ax.plot(px[:, 0], px[:, 1], color="red", lw=1.5)
    ax.plot(*px[0], "o", color="yellow", ms=7, label="start")
    for label, x, y in trajectory.waypoints:
        u, v = world_to_pixel([x, y], scene.resolution, scene.shape[0]) * s
        ax.plot(u, v, ".", color="white", ms=4)
        ax.annotate(label, (u, v), color="white", fontsize=6, xytext=(2, 2), textcoords="offset points")
    ax.set_title(f"{trajectory.name}: {trajectory.length:.0f} m, {trajectory.duration:.0f} s")
    ax.set_axis_off()
    ax.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_errors(results, path, title="", band=1.0):
    """results: {instance: [RepetitionResult]}; one panel per instance."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(results), 1, figsize=(8, 3.2 * len(results)), dpi=110,
                             sharex=True, squeeze=False)
    for ax, (instance, reps) in zip(axes[:, 0], results.items()):
        curves = [r.as_metrics_input() for r in reps]
        n = min(len(c.errors) for c in curves)
        t = curves[0].times[:n]
        stack = np.vstack([c.errors[:n] for c in curves])
        for c in curves:
            ax.plot(c.times, c.errors, lw=0.6, alpha=0.5)
        with warnings.catch_warnings():   # steps before any estimate: all NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            mean, std = np.nanmean(stack, 0), np.nanstd(stack, 0)
        ax.plot(t, mean, color="black", lw=1.4, label="mean")
        ax.fill_between(t, np.maximum(mean - std, 1e-3), mean + std, color="black", alpha=0.15,
                        label="+- std")
        ax.axhline(band, color="grey", ls="--", lw=1, label=f"{band:g} m band")
        ax.set_yscale("log")
        ax.set_ylabel("error (m)")
        ax.set_title(f"{title} - {instance} ({len(reps)} repetitions)")
        ax.legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
