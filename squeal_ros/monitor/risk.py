"""The fixed (mu_s, gamma) sample set of the squeal risk: scrambled Sobol points."""
from __future__ import annotations

import warnings

import numpy as np
from scipy.stats import qmc

__all__ = ["FrictionDraws", "unit_sobol"]


def unit_sobol(count: int, seed: int) -> np.ndarray:
    """``count`` scrambled Sobol points in [0, 1)², shape (count, 2), the same for the same seed.

    Counts that are not a power of two lose Sobol's balance properties (scipy warns);
    the points are still fixed and low-discrepancy.
    """
    generator = np.random.default_rng(seed)
    try:
        engine = qmc.Sobol(d=2, scramble=True, rng=generator)  # scipy >= 1.15
    except TypeError:
        engine = qmc.Sobol(d=2, scramble=True, seed=generator)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return engine.random(count)


class FrictionDraws:
    """(mu_s, gamma) draws: the unit points scaled onto [low, high] ranges (mu_s -, gamma s/m)."""

    def __init__(self, unit_points: np.ndarray, mu_s_range, gamma_range_s_per_m):
        (mu_low, mu_high), (gamma_low, gamma_high) = mu_s_range, gamma_range_s_per_m
        self.count = len(unit_points)
        self.mu_s = mu_low + unit_points[:, 0] * (mu_high - mu_low)
        self.gamma_s_per_m = gamma_low + unit_points[:, 1] * (gamma_high - gamma_low)
        for array in (self.mu_s, self.gamma_s_per_m):
            array.setflags(write=False)
