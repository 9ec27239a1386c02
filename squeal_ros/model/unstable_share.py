"""Share of friction draws for which the approximate criterion (eq. 14) finds a mode unstable.

Eq. (14) makes mode i grow when η_i ω_i + Φ_yi² c_yy < 0, so some mode grows exactly when
c_yy lies below the operating point's instability limit max_i(−η_i ω_i / Φ_yi²): the risk
of many (μ_s, γ) draws needs c_yy per draw (eq. 12) and one comparison, not growth rates.
"""

from __future__ import annotations

import numpy as np

from .contact import ContactLaw
from .creep import lateral_damping
from .wheel import ModalBasis

__all__ = ["instability_limit", "point_unstable_share", "unstable_share"]

_POINTS_PER_BLOCK = 128  # keeps the (points, draws) temporaries in cache
# ModalBasis.row_keys (f, η, each Φ_y row as bytes) → instability_limit of each table row, for a
# few wheels
_TABLE_LIMITS: dict = {}
_TABLE_LIMITS_SIZE = 8


def instability_limit(wheel: ModalBasis, phi_y) -> np.ndarray:
    """c_yy (N s/m) below which at least one mode grows by eq. (14), per row of ``phi_y`` (..., n).

    −inf where no mode moves at the contact (Φ_y² = 0 for all).
    """
    squared = np.asarray(phi_y, dtype=float) ** 2
    moving = squared != 0
    return np.where(moving, -wheel.modal_damping / np.where(moving, squared, 1.0), -np.inf).max(
        axis=-1
    )


def _table_limits(wheel: ModalBasis) -> np.ndarray:
    """instability_limit of each row of the wheel's Φ_y table, computed once per wheel (a few are
    kept)."""
    key = wheel.row_keys  # made once per basis
    limits = _TABLE_LIMITS.get(key)
    if limits is None:
        if len(_TABLE_LIMITS) >= _TABLE_LIMITS_SIZE:
            _TABLE_LIMITS.clear()
        limits = _TABLE_LIMITS[key] = instability_limit(wheel, wheel.phi_y)
    return limits


def _limit(wheel: ModalBasis, offsets):
    """instability_limit at lateral offsets (P,) or one (a float): one for all where the wheel's
    amplitudes, so the limit, do not depend on the offset (its one table row's), else (P, 1)."""
    if len(wheel.offsets_m) == 1:
        return _table_limits(wheel)[0]
    return instability_limit(wheel, wheel.amplitudes(np.atleast_1d(offsets))[0])[:, None]


def unstable_share(
    wheel: ModalBasis,
    contact: ContactLaw,
    alpha_rad,
    speed_m_s,
    load_n,
    lateral_offset_m,
    mu_s,
    gamma_s_per_m,
):
    """Share (P,) of the draws for which some mode is unstable by eq. (14), per operating point.

    ``alpha_rad``, ``speed_m_s``, ``load_n``, ``lateral_offset_m``: shape (P,) (SI); ``mu_s``
    and ``gamma_s_per_m`` (s/m): the D draws, shape (P, D) or (1, D) (a measured value
    replaces the draws with a column of shape (P, 1)). A point's share depends on that
    point alone, whatever the batch. Where the wheel's amplitudes do not depend on the
    offset, its one table row's limit serves every point (the offsets are not used).
    """
    alpha, speed, load, offset = (
        np.atleast_1d(np.asarray(v, dtype=float))
        for v in (alpha_rad, speed_m_s, load_n, lateral_offset_m)
    )
    mu_s, gamma = np.atleast_2d(mu_s), np.atleast_2d(gamma_s_per_m)
    draws = max(mu_s.shape[1], gamma.shape[1])  # they broadcast
    limit = _limit(wheel, offset)
    share = np.empty(alpha.shape)
    for start in range(0, alpha.size, _POINTS_PER_BLOCK):
        block = slice(start, start + _POINTS_PER_BLOCK)
        c_yy = lateral_damping(
            alpha[block, None],
            speed[block, None],
            load[block, None],
            mu_s[block] if mu_s.shape[0] > 1 else mu_s,
            gamma[block] if gamma.shape[0] > 1 else gamma,
            contact,
        )
        share[block] = (c_yy < (limit[block] if np.ndim(limit) else limit)).sum(axis=1) / draws
    return share


def point_unstable_share(
    wheel: ModalBasis,
    contact: ContactLaw,
    alpha_rad: float,
    speed_m_s: float,
    load_n: float,
    lateral_offset_m: float,
    mu_s,
    gamma_s_per_m,
) -> float:
    """:func:`unstable_share` of one operating point, the same bit for bit, without its (P,)
    arrays: the point's values as floats (SI), the D draws of ``mu_s`` and ``gamma_s_per_m``
    (s/m) with shape (D,), or a measured value as a float.

    The live monitor's one-point risk (issue 11: a single-sample assessment within 150 µs
    median): :func:`~squeal_ros.model.creep.lateral_damping` takes the point as floats.
    """
    limit = _limit(wheel, lateral_offset_m)
    c_yy = lateral_damping(alpha_rad, speed_m_s, load_n, mu_s, gamma_s_per_m, contact)
    unstable = c_yy < (limit.item() if isinstance(limit, np.ndarray) else limit)
    if isinstance(unstable, np.ndarray):  # (D,): the draws
        return int(np.count_nonzero(unstable)) / unstable.size
    return float(unstable)  # measured mu_s and gamma: one draw
