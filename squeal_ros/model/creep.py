"""Creep-friction law (eq. 4–8) and its linearisation (eq. 11–13).

All functions take plain floats or numpy arrays (broadcast together) in SI units:
creepage dimensionless, speed m/s, forces N, displacement m, γ in s/m.
The law is odd in the creepage: ``f_y(−ξ) = −f_y(ξ)``.

The friction coefficient μ = μ_s + γ V_x |ξ_y| (eq. 7) is floored at zero (a
velocity-weakening friction never turns into propulsion); the monitor and CLI reject
operating points where μ(α) ≤ 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .contact import ContactLaw

__all__ = [
    "ContactLinearisation",
    "creep_force",
    "critical_creepage",
    "friction_coefficient",
    "lateral_damping",
    "linearise",
    "normal_force",
]

_TINY_MU = 1e-12


def _float_of(function):
    """``function`` (a numpy ufunc) on a float, as a float: numpy's own result, bit for bit
    what it gives in an array (math's may differ from numpy's SIMD in the last bit)."""

    def on_float(value):
        return float(function(value))

    return on_float


class _PointMath:
    """The numpy functions of this module for one operating point in Python floats: the
    same operations, so the same bits as in an array, in ~10 µs instead of ~30 µs on 0-d
    arrays (issue 11: one assessment ≤ 150 µs, ``analyse`` of one point ≤ 100 µs). Where
    Python raises (a division by zero) the caller takes numpy's path and its inf/NaN."""

    exp = staticmethod(_float_of(np.exp))
    expm1 = staticmethod(_float_of(np.expm1))
    log1p = staticmethod(_float_of(np.log1p))
    sqrt = staticmethod(math.sqrt)  # correctly rounded, as numpy's
    sign = staticmethod(_float_of(np.sign))
    cbrt = staticmethod(_float_of(np.cbrt))

    @staticmethod
    def maximum(value, floor):
        return floor if floor > value else value  # NaN stays NaN, as in numpy

    @staticmethod
    def where(condition, if_true, if_false):
        return if_true if condition else if_false


def _floats(*values) -> tuple[float, ...] | None:
    """The values as floats where all are scalars (one operating point), else None."""
    for value in values:
        if not isinstance(value, (float, int)):
            return None
    return tuple(map(float, values))


def normal_force(u_z, load_n, static_penetration_m):
    """Hertz vertical force f_z(u_z) = N ((δ_s − u_z)/δ_s)^(3/2), eq. (4); 0 once u_z ≥ δ_s (loss
    of contact)."""
    closure = np.maximum(1.0 - np.asarray(u_z, dtype=float) / static_penetration_m, 0.0)
    return load_n * closure * np.sqrt(closure)


def friction_coefficient(creepage, speed_m_s, mu_s, gamma_s_per_m):
    """Velocity-weakening friction μ = μ_s + γ V_x |ξ_y|, eq. (7), floored at 0."""
    return np.maximum(mu_s + gamma_s_per_m * speed_m_s * np.abs(creepage), 0.0)


def creep_force(normal_force_n, creepage, speed_m_s, mu_s, gamma_s_per_m, contact: ContactLaw):
    """Lateral creep-friction force f_y(f_z, ξ_y) in N, eq. (5)–(7).

    f_y = μ f_z (1 − exp(−ξ̄)) sgn ξ, with ξ̄ = G a₁ b₁ C22 f_z^(2/3) |ξ| / (μ f_z) (eq. 6).
    Zero when the wheel has lost contact (f_z = 0).
    """
    f_z = np.asarray(normal_force_n, dtype=float)
    creepage = np.asarray(creepage, dtype=float)
    mu = np.maximum(friction_coefficient(creepage, speed_m_s, mu_s, gamma_s_per_m), _TINY_MU)
    saturation = mu * f_z
    with np.errstate(divide="ignore", invalid="ignore"):
        xi_bar = contact.creep_coefficient(f_z) * np.abs(creepage) / saturation
    xi_bar = np.where(saturation > 0, xi_bar, 0.0)  # no contact: no force
    return saturation * -np.expm1(-xi_bar) * np.sign(creepage)


@dataclass(frozen=True)
class ContactLinearisation:
    """Contact coefficients at the quasi-static equilibrium f_z = N, ξ_y = α.

    ``k_zz`` Hertz stiffness (N/m, eq. 11), ``c_yy`` lateral contact damping (N s/m,
    eq. 12; negative past α_c when γ < 0), ``k_yz`` vertical/lateral cross-stiffness
    (N/m, eq. 13), ``creep_force`` T_y (N, eq. 8). Fields are floats or arrays.
    """

    k_zz: np.ndarray
    c_yy: np.ndarray
    k_yz: np.ndarray
    creep_force: np.ndarray


def linearise(
    alpha, speed_m_s, load_n, mu_s, gamma_s_per_m, contact: ContactLaw
) -> ContactLinearisation:
    """Analytic derivatives of eq. (4)–(7) at u_z = 0, v_y = 0 (eq. 11–13) and T_y (eq. 8).

    With x = K|α|/(μN), K = K(N) and μ = μ(α) (μ > 0 assumed):
      ∂f_y/∂ξ   = γ V_x N (1 − e^−x) + K e^−x μ_s/μ
                  (so c_yy = (∂f_y/∂ξ) / V_x, since ξ = α − v_y/V_x)
      ∂f_y/∂f_z = sgn α · μ ((1 − e^−x) − (x/3) e^−x)
                  (so k_yz = k_zz ∂f_y/∂f_z, since ∂f_z/∂u_z = −k_zz)
      k_zz = 3N / (2 δ_s)
    c_yy is the same, bit for bit, as :func:`lateral_damping` gives, and one point in
    floats gives what it gives in an array.
    """
    point = _floats(alpha, speed_m_s, load_n, mu_s, gamma_s_per_m)
    if point is not None:
        try:
            return _linearise(*point, contact, _PointMath)
        except ArithmeticError:
            pass  # numpy's inf and NaN below
    return _linearise(
        *(np.asarray(v, dtype=float) for v in (alpha, speed_m_s, load_n)),
        mu_s,
        gamma_s_per_m,
        contact,
        np,
    )


def _linearise(alpha, speed, load, mu_s, gamma_s_per_m, contact, xp) -> ContactLinearisation:
    """:func:`linearise` with the functions of ``xp`` (numpy, or _PointMath for floats)."""
    creep_coefficient = _creep_coefficient(contact, load, xp)
    mu, minus_x = _friction_state(
        abs(alpha), speed, load, mu_s, gamma_s_per_m, creep_coefficient, xp
    )
    decay = xp.exp(minus_x)
    saturated = -xp.expm1(minus_x)
    sign = xp.sign(alpha)
    slope_normal = sign * mu * (saturated + minus_x * decay / 3.0)
    k_zz = 1.5 * load / _static_penetration(contact, load, xp)
    creep_force = sign * mu * load * saturated
    c_yy = _damping(mu, decay, speed, load, mu_s, gamma_s_per_m, creep_coefficient)
    return ContactLinearisation(
        k_zz=k_zz, c_yy=c_yy, k_yz=k_zz * slope_normal, creep_force=creep_force
    )


def _creep_coefficient(contact: ContactLaw, load, xp):
    """K(N) (:meth:`ContactLaw.creep_coefficient`), a float for one point."""
    if xp is _PointMath:
        root = _PointMath.cbrt(load)
        return contact.creep_coefficient_unit * (root * root)
    return contact.creep_coefficient(load)


def _static_penetration(contact: ContactLaw, load, xp):
    """δ_s(N) (:meth:`ContactLaw.static_penetration`), a float for one point."""
    if xp is _PointMath:
        root = _PointMath.cbrt(load)
        return contact.penetration_unit * (root * root)
    return contact.static_penetration(load)


def _friction_state(magnitude, speed, load, mu_s, gamma_s_per_m, creep_coefficient, xp=np):
    """μ = μ_s + γ V_x |α| floored (eq. 7) and −x = −K|α|/(μN), of the broadcast shape."""
    mu = mu_s + gamma_s_per_m * (speed * magnitude)  # eq. (7)
    if isinstance(mu, np.ndarray):
        np.maximum(mu, _TINY_MU, out=mu)  # floored, in place: the array is this call's own
    else:
        mu = xp.maximum(mu, _TINY_MU)  # floored
    return mu, -(creep_coefficient * magnitude / load) / mu


def _damping(mu, decay, speed, load, mu_s, gamma_s_per_m, creep_coefficient):
    """c_yy = (γ V_x N + e^−x (K μ_s/μ − γ V_x N)) / V_x (eq. 12) from μ and e^−x."""
    slope = mu_s / mu
    slope *= creep_coefficient
    weakening = gamma_s_per_m * (speed * load)  # γ V_x N
    slope -= weakening
    slope *= decay
    slope += weakening
    slope /= speed
    return slope if isinstance(slope, np.ndarray) and slope.shape else float(slope)


def lateral_damping(alpha, speed_m_s, load_n, mu_s, gamma_s_per_m, contact: ContactLaw):
    """Lateral contact damping c_yy = (∂f_y/∂ξ) / V_x in N s/m (eq. 12); see :func:`linearise`.

    ∂f_y/∂ξ = γ V_x N + e^−x (K μ_s/μ − γ V_x N). Broadcasts its arguments, in place: for
    many friction draws per operating point pass the point's values with shape (P, 1) and
    the draws' mu_s, gamma with shape (1, D), so that what depends on the point alone is
    computed once per point. One point may also come as Python numbers ``alpha``,
    ``speed_m_s``, ``load_n`` (the draws as arrays or numbers): what depends on the point
    alone is then float arithmetic (:class:`_PointMath`), the same operations, so the same
    bits as in an array (the live monitor's one-point risk; issue 11: a single-sample
    assessment within 150 µs median).
    """
    point = _floats(alpha, speed_m_s, load_n)
    if point is None:
        point, xp = (np.asarray(v, dtype=float) for v in (alpha, speed_m_s, load_n)), np
    else:
        xp = _PointMath
    alpha, speed, load = point
    creep_coefficient = _creep_coefficient(contact, load, xp)
    try:
        mu, minus_x = _friction_state(
            abs(alpha), speed, load, mu_s, gamma_s_per_m, creep_coefficient, xp
        )
        decay = (
            np.exp(minus_x, out=minus_x) if isinstance(minus_x, np.ndarray) else xp.exp(minus_x)
        )
        return _damping(mu, decay, speed, load, mu_s, gamma_s_per_m, creep_coefficient)
    except ArithmeticError:  # a division by zero in floats: numpy's inf and NaN
        return lateral_damping(np.asarray(alpha), speed, load, mu_s, gamma_s_per_m, contact)


def critical_creepage(speed_m_s, load_n, mu_s, gamma_s_per_m, contact: ContactLaw):
    """Critical creepage α_c (rad) where c_yy changes sign; NaN where there is none (γ ≥ 0).

    Setting ∂f_y/∂ξ = 0 in :func:`linearise` and eliminating μ with eq. (7) leaves one
    equation in x = Kα/(μN) alone:  e^x − 1 − x = β,  β = K / (|γ| V_x N).
    Its left side is convex and increasing on x > 0 with a single root, which lies in
    the bracket [ln(1 + β), √(2β)] ∩ [ln(1 + β), ln(2 + 2β)]. Newton's method from
    ln(1 + β + ln(1 + β)) — the second fixed-point iterate of x = ln(1 + β + x) —
    lands above the root after at most one step and then decreases monotonically
    onto it; six steps reach machine precision for β ≥ 1 (β ≫ 1 for steel contacts).
    Below β = 1 the start √(2β), an upper bound, is used. Then
      α_c = x μ_s N / (K + |γ| V_x N x).
    α_c does not depend on α; the law is symmetric, so |α| > α_c is the condition.
    Returns a float for scalar inputs, else an array.
    """
    point = _floats(speed_m_s, load_n, mu_s, gamma_s_per_m)
    if point is not None:
        speed, load, mu_s_value, gamma = point
        weakening = -gamma * speed * load  # |γ| V_x N (N s/m · m/s)
        if not weakening > 0:
            return math.nan
        try:
            return _critical_creepage(weakening, load, mu_s_value, contact, _PointMath)
        except ArithmeticError:
            pass  # numpy's inf and NaN below
    speed, load, mu_s_arr, gamma = (
        np.asarray(v, dtype=float) for v in (speed_m_s, load_n, mu_s, gamma_s_per_m)
    )
    weakening = -gamma * speed * load
    with np.errstate(all="ignore"):  # lanes without a root (weakening <= 0) are masked below
        alpha_c = _critical_creepage(weakening, load, mu_s_arr, contact, np)
    if not alpha_c.ndim:
        return float(alpha_c) if weakening > 0 else math.nan
    return np.where(weakening > 0, alpha_c, np.nan)


def _critical_creepage(weakening, load, mu_s, contact, xp):
    """α_c of :func:`critical_creepage` from |γ| V_x N > 0: Newton on e^x − 1 − x = β
    (with the functions of ``xp``: numpy, or _PointMath for floats)."""
    creep_coefficient = _creep_coefficient(contact, load, xp)
    beta = creep_coefficient / weakening
    x = xp.where(beta >= 1.0, xp.log1p(beta + xp.log1p(beta)), xp.sqrt(2.0 * beta))
    for _ in range(6):
        growth = xp.expm1(x)
        x, before = x - (growth - x - beta) / growth, x
        if xp is _PointMath and x == before:  # a fixed point: the steps left change nothing
            break
    return x * mu_s * load / (creep_coefficient + weakening * x)
