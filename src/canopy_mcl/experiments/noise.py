"""Synthesized sensor noise per 30 Hz step (paper section III, reference section 1): scan noise
sigma, odometry slippage sigma and drift mu on x and y. Seeded: one generator per repetition."""
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class NoiseModel:
    scan_sigma: float = 0.0      # m, Gaussian noise on every finite range
    odom_sigma_x: float = 0.0    # m per step, odometry slippage
    odom_sigma_y: float = 0.0
    odom_mu_x: float = 0.0       # m per step, odometry drift
    odom_mu_y: float = 0.0

    def __post_init__(self):
        for k, v in asdict(self).items():
            if not np.isfinite(v) or (k.startswith(("scan_sigma", "odom_sigma")) and v < 0):
                raise ValueError(f"noise {k} must be a finite number{' >= 0' if 'sigma' in k else ''}, got {v}")

    def describe(self):
        parts = [f"{k}={v:g}" for k, v in asdict(self).items() if v]
        return ", ".join(parts) if parts else "no noise"


def odometry(poses, noise: NoiseModel, rng):
    """Wheel odometry poses (N, 3) in an odom frame that starts at the robot's first pose: each
    step's true increment in the robot's frame (x forward, y left, as a wheel encoder measures
    it), plus N(mu, sigma) on its x and y there, composed. For the paper's vehicle, which never
    turns, the robot's frame is the world's."""
    poses = np.asarray(poses, float)
    inc = np.diff(poses, axis=0)
    n = len(inc)
    yaw = poses[:-1, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    forward = c * inc[:, 0] + s * inc[:, 1]
    left = c * inc[:, 1] - s * inc[:, 0]
    forward += noise.odom_mu_x + noise.odom_sigma_x * rng.standard_normal(n)
    left += noise.odom_mu_y + noise.odom_sigma_y * rng.standard_normal(n)
    turn = (inc[:, 2] + np.pi) % (2 * np.pi) - np.pi
    heading = np.concatenate([[0.0], np.cumsum(turn)])   # the odom frame's, 0 at the start
    ch, sh = np.cos(heading[:-1]), np.sin(heading[:-1])
    step = np.column_stack([ch * forward - sh * left, sh * forward + ch * left, turn])
    out = np.vstack([np.zeros((1, 3)), np.cumsum(step, axis=0)])
    out[:, 2] = (heading + np.pi) % (2 * np.pi) - np.pi
    return out


def noisy_ranges(ranges, sigma, rng, range_min=0.0):
    """Ranges with N(0, sigma) on every finite beam, kept >= range_min; inf and NaN unchanged."""
    r = np.array(ranges, np.float32)
    if sigma > 0:
        ok = np.isfinite(r)
        r[ok] = np.maximum(r[ok] + sigma * rng.standard_normal(int(ok.sum())), range_min)
    return r
