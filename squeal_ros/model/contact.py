"""Wheel/rail normal and tangential contact parameters (paper, Appendix A).

Hertz's theory gives the static penetration and the contact ellipse from the four
principal radii of curvature; Kalker's linear theory gives the lateral creepage
coefficient C22. Together they give the creep coefficient

    K(f_z) = G a b C22 = G a1 b1 C22 f_z^(2/3)         [N per unit creepage]

that appears in eq. (6), and the static penetration δ_s(N) of eq. (4) and (A.1).
Both scale with the normal force as f_z^(2/3), so a :class:`ContactLaw` stores the
two coefficients ``K(1 N)`` and ``δ_s(1 N)``.

Units: SI throughout (m, N, Pa).

No scipy here, so that importing the monitor and every command does not load it (the CLI
imports in 0.45 s instead of 1.4 s; ``test/test_imports.py``): the complete elliptic integrals
(by the AGM) and the interpolation of Kalker's table (PCHIP) are our own, tested against
``scipy.special.ellipk``/``ellipe`` and ``PchipInterpolator``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "ContactGeometry",
    "ContactLaw",
    "HertzContact",
    "hertz_coefficients",
    "hertz_contact",
    "kalker_c22",
    "shear_modulus",
]

# Kalker's creepage coefficient C22 of the linear theory of rolling contact for
# elliptical contact areas (Kalker 1990, Table E.3; the figures as tabulated in the
# CONTACT library's ``linrol``), at Poisson ratios 0, 0.25 and 0.5.
# ``a`` is the semi-axis along the rolling direction x, ``b`` the lateral one.
_KALKER_NU = (0.0, 0.25, 0.5)
# rows for a/b = 0.1, 0.2, ..., 1.0  (a < b)
_C22_A_LESS_B = (
    (2.51, 2.52, 2.53),
    (2.59, 2.63, 2.66),
    (2.68, 2.75, 2.81),
    (2.78, 2.88, 2.98),
    (2.88, 3.01, 3.14),
    (2.98, 3.14, 3.31),
    (3.09, 3.28, 3.48),
    (3.19, 3.41, 3.65),
    (3.29, 3.54, 3.82),
    (3.40, 3.67, 3.98),
)
# rows for b/a = 0.1, 0.2, ..., 1.0  (a > b)
_C22_A_GREATER_B = (
    (10.7, 12.8, 16.0),
    (6.96, 8.14, 9.79),
    (5.57, 6.40, 7.51),
    (4.84, 5.48, 6.31),
    (4.37, 4.90, 5.56),
    (4.06, 4.50, 5.04),
    (3.82, 4.21, 4.67),
    (3.65, 3.99, 4.39),
    (3.51, 3.81, 4.16),
    (3.40, 3.67, 3.98),
)
KALKER_AXIS_RATIO_RANGE = (0.1, 10.0)


def _kalker_table():
    """Table as (log(a/b) nodes, C22 rows), one continuous axis across a/b = 1."""
    g = np.arange(1, 11) / 10.0
    a_over_b = np.concatenate([g, 1.0 / g[-2::-1]])
    c22 = np.array(_C22_A_LESS_B + _C22_A_GREATER_B[-2::-1])
    return np.log(a_over_b), c22


def _pchip_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Node derivatives of the shape-preserving piecewise cubic (Fritsch and Carlson 1980; as
    scipy's PchipInterpolator): weighted harmonic means of the neighbouring secants, zero at
    extrema, and the three-point end formula kept monotone."""
    h = np.diff(x)
    secant = np.diff(y) / h
    slopes = np.zeros_like(y)
    w1, w2 = 2.0 * h[1:] + h[:-1], h[1:] + 2.0 * h[:-1]
    same_sign = secant[:-1] * secant[1:] > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = (w1 + w2) / (w1 / secant[:-1] + w2 / secant[1:])
    slopes[1:-1] = np.where(same_sign, harmonic, 0.0)
    for end, (h0, h1, m0, m1) in (
        (0, (h[0], h[1], secant[0], secant[1])),
        (-1, (h[-1], h[-2], secant[-1], secant[-2])),
    ):
        d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
        if np.sign(d) != np.sign(m0):
            d = 0.0
        elif np.sign(m0) != np.sign(m1) and abs(d) > 3.0 * abs(m0):
            d = 3.0 * m0
        slopes[end] = d
    return slopes


def _pchip(x: np.ndarray, y: np.ndarray, slopes: np.ndarray, at: float) -> float:
    """The cubic Hermite interpolant through (x, y) with node derivatives ``slopes``, at ``at``."""
    k = min(max(int(np.searchsorted(x, at, side="right")) - 1, 0), len(x) - 2)
    h = x[k + 1] - x[k]
    t = (at - x[k]) / h
    return float(
        (2 * t**3 - 3 * t**2 + 1) * y[k]
        + (t**3 - 2 * t**2 + t) * h * slopes[k]
        + (-2 * t**3 + 3 * t**2) * y[k + 1]
        + (t**3 - t**2) * h * slopes[k + 1]
    )


_LOG_AOB, _C22_TABLE = _kalker_table()
# Shape-preserving interpolation in log(a/b) of each Poisson column: node derivatives.
_C22_SLOPES = [_pchip_slopes(_LOG_AOB, _C22_TABLE[:, k]) for k in range(3)]


def kalker_c22(a_over_b: float, poisson_ratio: float) -> float:
    """Kalker's lateral creepage coefficient C22 (dimensionless).

    ``a_over_b`` is the ratio of the longitudinal (rolling direction) to the lateral
    semi-axis, within [0.1, 10]; ``poisson_ratio`` within [0, 0.5]. The table is
    interpolated monotonically in log(a/b), then 1/C22 quadratically in ν through
    Kalker's three Poisson ratios (exact at the table points).
    """
    lo, hi = KALKER_AXIS_RATIO_RANGE
    if not (lo <= a_over_b <= hi):
        raise ValueError(
            f"contact ellipse axis ratio a/b = {a_over_b:.4g} is outside Kalker's table "
            f"[{lo}, {hi}]"
        )
    if not (0.0 <= poisson_ratio <= 0.5):
        raise ValueError(f"poisson_ratio = {poisson_ratio!r} must be within [0, 0.5]")
    x = math.log(a_over_b)
    inverse = [1.0 / _pchip(_LOG_AOB, _C22_TABLE[:, k], _C22_SLOPES[k], x) for k in range(3)]
    nu0, nu1, nu2 = _KALKER_NU
    nu = poisson_ratio
    lagrange = (
        (nu - nu1) * (nu - nu2) / ((nu0 - nu1) * (nu0 - nu2)),
        (nu - nu0) * (nu - nu2) / ((nu1 - nu0) * (nu1 - nu2)),
        (nu - nu0) * (nu - nu1) / ((nu2 - nu0) * (nu2 - nu1)),
    )
    return 1.0 / sum(w * c for w, c in zip(lagrange, inverse))


def shear_modulus(young_modulus: float, poisson_ratio: float) -> float:
    """Shear modulus G = E / (2(1 + ν)) in Pa.

    The paper's text prints G = E/2(1 − ν²), which is not a shear modulus; for
    identical wheel and rail steel the elastic relation G = E/(2(1 + ν)) is used.
    """
    return young_modulus / (2.0 * (1.0 + poisson_ratio))


def elliptic_integrals(m: float) -> tuple[float, float]:
    """Complete elliptic integrals K(m), E(m) of parameter m = e² in [0, 1), by the
    arithmetic-geometric mean: K = π / (2 AGM(1, √(1−m))), E = K (1 − Σ 2^(n−1) c_n²)
    with c_0² = m, c_(n+1) = (a_n − b_n)/2 (Abramowitz and Stegun 17.6)."""
    if not 0.0 <= m < 1.0:
        raise ValueError(f"elliptic parameter m = {m!r} must be within [0, 1)")
    a, b = 1.0, math.sqrt(1.0 - m)
    total, weight = 0.5 * m, 0.5
    for _ in range(12):  # quadratic convergence: 6 steps reach the last bit for m ≤ 1 − 1e-16
        a, b, c = 0.5 * (a + b), math.sqrt(a * b), 0.5 * (a - b)
        weight *= 2.0
        total += weight * c * c
        if c <= 1e-17 * a:
            break
    k = math.pi / (2.0 * a)
    return k, k * (1.0 - total)


def _eccentricity_squared(curvature_ratio: float) -> float:
    """e² of the Hertz ellipse for curvature sums with ratio B/A ≥ 1.

    Solves B/A = ((a/b)² E(e) − K(e)) / (K(e) − E(e)) with (b/a)² = 1 − e²
    (Johnson, Contact Mechanics, eq. 4.39), for a the semi-axis along the direction
    of the smaller curvature sum. The right side increases with e² from 1 (e = 0)
    to ∞ (e → 1): bisection in log(1 − e²) to the last bit of the computed ratio. Near
    B/A = 1 (B/A − 1 ≈ 3e²/4) the ratio's cancellation leaves e² an absolute error up to
    2e-8, i.e. a/b = √(1 − e²) within 1e-8.
    """
    if curvature_ratio <= 1.0 + 1e-12:
        return 0.0

    def ratio(m):  # m = e²
        k, e = elliptic_integrals(m)
        return ((e / (1.0 - m)) - k) / (k - e)

    low, high = math.log(1.0 - 1e-14), math.log(1e-15)  # log(1 − m) from m = 1e-14 to 1 − 1e-15
    for _ in range(200):
        middle = 0.5 * (low + high)
        if middle in (low, high):
            break
        if ratio(-math.expm1(middle)) < curvature_ratio:
            low = middle
        else:
            high = middle
    return -math.expm1(0.5 * (low + high))


def hertz_coefficients(theta: float) -> tuple[float, float, float]:
    """Hertz's coefficients (m, n, r) as functions of the angle θ (rad), eq. (A.2).

    cos θ = |B − A| / (B + A). With e the ellipse eccentricity, K and E complete
    elliptic integrals of the first and second kind:
    m = (2E/(π(1−e²)))^(1/3), n = m √(1−e²), r = m² (1−e²) K / E.
    They give the major semi-axis m·c, the minor n·c with
    c = ((3/2) N (1−ν²) / (E_young (A+B)))^(1/3), and δ_s by eq. (A.1).
    θ = π/2 (A = B, circular contact) gives m = n = r = 1.
    """
    if not (0.0 < theta <= math.pi / 2):
        raise ValueError(f"Hertz angle theta = {theta!r} rad must be within (0, pi/2]")
    cos_theta = math.cos(theta)
    ratio = (1.0 + cos_theta) / (1.0 - cos_theta)  # B/A with B ≥ A
    m_ecc = _eccentricity_squared(ratio)
    k, e = elliptic_integrals(m_ecc)
    m = (2.0 * e / (math.pi * (1.0 - m_ecc))) ** (1.0 / 3.0)
    n = m * math.sqrt(1.0 - m_ecc)
    r = m * m * (1.0 - m_ecc) * k / e
    return float(m), float(n), float(r)


@dataclass(frozen=True)
class ContactGeometry:
    """Principal radii of curvature at the contact point (m) and the steel's elasticity.

    Radii are positive when convex, negative when concave, ``math.inf`` for a straight
    generator. The defaults are the calibrated reference contact: the paper's 0.85 m
    wheel (rolling radius 0.425 m) on a straight rail with a 0.3 m head (UIC 60 crown);
    the wheel's transverse radius, a hollow-worn tread of −0.6506 m, is calibrated so
    that α_c = 13.2 mrad at the paper's reference configuration (Table 2). That gives
    K = G a b C22 ≈ 7.70 MN at N = 45 kN.
    """

    wheel_rolling_radius_m: float = 0.425
    wheel_transverse_radius_m: float = -0.6506
    rail_longitudinal_radius_m: float = math.inf
    rail_transverse_radius_m: float = 0.3
    young_modulus_pa: float = 210e9
    poisson_ratio: float = 0.3


@dataclass(frozen=True)
class HertzContact:
    """Hertz contact under one normal load (m, N)."""

    load_n: float
    static_penetration_m: float  # δ_s, eq. (A.1)
    semi_axis_longitudinal_m: float  # a, along the rolling direction
    semi_axis_lateral_m: float  # b
    c22: float
    shear_modulus_pa: float

    @property
    def creep_coefficient_n(self) -> float:
        """K = G a b C22 (N per unit creepage), the slope of eq. (5) at ξ_y = 0."""
        return (
            self.shear_modulus_pa
            * self.semi_axis_longitudinal_m
            * self.semi_axis_lateral_m
            * self.c22
        )


def hertz_contact(geometry: ContactGeometry, load_n: float) -> HertzContact:
    """Hertz contact of ``geometry`` under ``load_n`` (N): eq. (A.1)–(A.5) and Kalker's C22."""
    radii = (
        geometry.wheel_rolling_radius_m,
        geometry.wheel_transverse_radius_m,
        geometry.rail_longitudinal_radius_m,
        geometry.rail_transverse_radius_m,
    )
    if any(r == 0 or math.isnan(r) for r in radii):
        raise ValueError(f"radii of curvature {radii} m must be non-zero (inf for straight)")
    if not (geometry.young_modulus_pa > 0 and math.isfinite(geometry.young_modulus_pa)):
        raise ValueError(f"young_modulus_pa = {geometry.young_modulus_pa!r} must be positive")
    if not (load_n > 0 and math.isfinite(load_n)):
        raise ValueError(f"load = {load_n!r} N must be positive and finite")
    curv_a = 0.5 * (
        1.0 / geometry.wheel_rolling_radius_m + 1.0 / geometry.rail_longitudinal_radius_m
    )  # (A.3)
    curv_b = 0.5 * (
        1.0 / geometry.wheel_transverse_radius_m + 1.0 / geometry.rail_transverse_radius_m
    )  # (A.4)
    if not (curv_a > 0 and curv_b > 0):
        raise ValueError(
            f"curvature sums A = {curv_a:.4g} 1/m and B = {curv_b:.4g} 1/m must both be positive "
            "(a concave radius must exceed the convex one it meets)"
        )
    total = curv_a + curv_b
    nu = geometry.poisson_ratio
    theta = math.acos(min(1.0, abs(curv_b - curv_a) / total))  # (A.2)
    if theta == 0.0:
        raise ValueError(
            "contact is a line (one curvature sum is zero): Hertz's ellipse is undefined"
        )
    m, n, r = hertz_coefficients(theta)
    compliance = 1.5 * load_n * (1.0 - nu * nu) / geometry.young_modulus_pa
    penetration = r * (compliance * compliance * total) ** (1.0 / 3.0)  # (A.1)
    scale = (compliance / total) ** (1.0 / 3.0)  # (A.5): a b = m n scale²
    major, minor = m * scale, n * scale
    # the major axis lies along the direction of the smaller curvature sum
    a, b = (major, minor) if curv_a <= curv_b else (minor, major)
    return HertzContact(
        load_n=load_n,
        static_penetration_m=penetration,
        semi_axis_longitudinal_m=a,
        semi_axis_lateral_m=b,
        c22=kalker_c22(a / b, nu),
        shear_modulus_pa=shear_modulus(geometry.young_modulus_pa, nu),
    )


@dataclass(frozen=True)
class ContactLaw:
    """Load scaling of the contact: K(f_z) = K₁ f_z^(2/3), δ_s(N) = δ₁ N^(2/3).

    ``creep_coefficient_unit`` is K₁ = G a₁ b₁ C22 (N^(1/3)), the factor of eq. (6);
    ``penetration_unit`` is δ₁ (m N^(-2/3)) of eq. (A.1).
    """

    creep_coefficient_unit: float
    penetration_unit: float

    @classmethod
    def from_geometry(cls, geometry: ContactGeometry) -> ContactLaw:
        unit = hertz_contact(geometry, 1.0)
        return cls(unit.creep_coefficient_n, unit.static_penetration_m)

    @classmethod
    def from_reference(
        cls, creep_coefficient_n: float, static_penetration_m: float, reference_load_n: float
    ) -> ContactLaw:
        """From a known creep coefficient K (N) and penetration δ_s (m) at one load (N)."""
        for name, value in (
            ("creep_coefficient_n", creep_coefficient_n),
            ("static_penetration_m", static_penetration_m),
            ("reference_load_n", reference_load_n),
        ):
            if not (value > 0 and math.isfinite(value)):
                raise ValueError(f"{name} = {value!r} must be positive and finite")
        scale = reference_load_n ** (2.0 / 3.0)
        return cls(creep_coefficient_n / scale, static_penetration_m / scale)

    def creep_coefficient(self, normal_force_n):
        """K(f_z) = G a b C22 in N (array-friendly)."""
        root = np.cbrt(normal_force_n)
        return self.creep_coefficient_unit * (
            root * root
        )  # not root ** 2: on a scalar that is pow(), on an array a product

    def static_penetration(self, load_n):
        """δ_s(N) in m, eq. (A.1)."""
        root = np.cbrt(load_n)
        return self.penetration_unit * (root * root)
