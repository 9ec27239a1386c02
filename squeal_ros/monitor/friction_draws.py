"""The fixed (mu_s, gamma) sample set of the squeal risk: scrambled Sobol points (2 dimensions).

Our own, not ``scipy.stats.qmc.Sobol``: importing scipy.stats would triple the import time of
the monitor and of every command (see ``squeal_ros.model.contact``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["FrictionDraws", "unit_sobol"]

_BITS = 30  # binary digits of each coordinate


def _columns(dimension: int) -> list[int]:
    """Generating matrix of Sobol's first (identity) or second (Pascal's triangle mod 2) dimension,
    column j (the weight of bit j of the point index) as an integer,
    most significant bit = first digit."""
    columns = []
    for j in range(_BITS):
        if dimension == 0:
            columns.append(1 << (_BITS - 1 - j))
        else:  # digit r of column j is binom(j, r) mod 2, i.e. r a submask of j
            columns.append(sum(1 << (_BITS - 1 - r) for r in range(j + 1) if r & j == r))
    return columns


def _scrambled(columns: list[int], rng: np.random.Generator) -> list[int]:
    """Linear matrix scrambling: L·C mod 2 with L random lower-triangular with a unit diagonal."""
    rows = [
        (1 << (_BITS - 1 - r))
        | int(sum(int(bit) << (_BITS - 1 - q) for q, bit in enumerate(rng.integers(0, 2, r))))
        for r in range(_BITS)
    ]
    return [
        sum(1 << (_BITS - 1 - r) for r, row in enumerate(rows) if bin(row & column).count("1") % 2)
        for column in columns
    ]


def unit_sobol(count: int, seed: int) -> np.ndarray:
    """``count`` scrambled Sobol points in [0, 1)², shape (count, 2), the same for the same seed.

    The first two Sobol dimensions (a (0, 2)-sequence in base 2) with a linear matrix scrambling
    and a random digital shift (Matoušek 1998), drawn from ``numpy.random.default_rng(seed)``:
    the first 2^m points put one point in each of the 2^m cells of any dyadic partition of the
    square into 2^m equal rectangles (e.g. 16 × 16 for 256). Other counts are still fixed and
    low-discrepancy.
    """
    rng = np.random.default_rng(seed)
    index = np.arange(count, dtype=np.int64)
    points = np.zeros((count, 2), dtype=np.int64)
    for dimension in range(2):
        columns = _scrambled(_columns(dimension), rng)
        for j, column in enumerate(columns[: max(int(count - 1).bit_length(), 1)]):
            points[:, dimension] ^= ((index >> j) & 1) * column
        points[:, dimension] ^= int(rng.integers(0, 1 << _BITS))
    return points / float(1 << _BITS)


class FrictionDraws:
    """(mu_s, gamma) draws: the unit points scaled onto [low, high] ranges (mu_s -, gamma s/m)."""

    def __init__(self, unit_points: np.ndarray, mu_s_range, gamma_range_s_per_m):
        (mu_low, mu_high), (gamma_low, gamma_high) = mu_s_range, gamma_range_s_per_m
        self.count = len(unit_points)
        self.mu_s = mu_low + unit_points[:, 0] * (mu_high - mu_low)
        self.gamma_s_per_m = gamma_low + unit_points[:, 1] * (gamma_high - gamma_low)
        for array in (self.mu_s, self.gamma_s_per_m):
            array.setflags(write=False)
