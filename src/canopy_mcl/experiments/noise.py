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
    """Odometry poses (N, 3) in an odom frame starting at (0, 0, 0): the sum of the true
    increments plus N(mu, sigma) per step on x and y (the vehicle never turns)."""
    poses = np.asarray(poses, float)
    inc = np.diff(poses, axis=0)
    n = len(inc)
    inc[:, 0] += noise.odom_mu_x + noise.odom_sigma_x * rng.standard_normal(n)
    inc[:, 1] += noise.odom_mu_y + noise.odom_sigma_y * rng.standard_normal(n)
    return np.vstack([np.zeros((1, 3)), np.cumsum(inc, axis=0)])


def noisy_ranges(ranges, sigma, rng, range_min=0.0):
    """Ranges with N(0, sigma) on every finite beam, kept >= range_min; inf and NaN unchanged."""
    r = np.array(ranges, np.float32)
    if sigma > 0:
        ok = np.isfinite(r)
        r[ok] = np.maximum(r[ok] + sigma * rng.standard_normal(int(ok.sum())), range_min)
    return r
