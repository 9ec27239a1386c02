"""Hertz contact and Kalker's C22 (Appendix A) against tables and independent derivations."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from squeal_ros.model.contact import (
    ContactGeometry,
    ContactLaw,
    elliptic_integrals,
    hertz_coefficients,
    hertz_contact,
    kalker_c22,
    shear_modulus,
)

# Hertz's coefficients m, n as classically tabulated (Timoshenko & Goodier, Theory of Elasticity).
# Those tables carry errors of a few parts per thousand (Cooper, J. Appl. Mech. 36, 1969), hence
# the tolerance; exactness is checked independently below (sphere, Boussinesq integral).
HERTZ_TABLE = {
    30: (2.731, 0.493),
    35: (2.397, 0.530),
    40: (2.136, 0.567),
    45: (1.926, 0.604),
    50: (1.754, 0.641),
    55: (1.611, 0.678),
    60: (1.486, 0.717),
    65: (1.378, 0.759),
    70: (1.284, 0.802),
    75: (1.202, 0.846),
    80: (1.128, 0.893),
    85: (1.061, 0.944),
    90: (1.000, 1.000),
}


@pytest.mark.parametrize("degrees", sorted(HERTZ_TABLE))
def test_hertz_coefficients_match_the_table(degrees):
    m, n, _r = hertz_coefficients(math.radians(degrees))
    m_table, n_table = HERTZ_TABLE[degrees]
    assert m == pytest.approx(m_table, rel=3e-3)
    assert n == pytest.approx(n_table, rel=3e-3)


def test_circular_contact_is_the_sphere_solution():
    # two spheres of radius R: a = (3 N R / (4 E*))^(1/3), delta = a^2 / R, E* = E / (2 (1 - nu^2))
    radius, load, young, nu = 0.5, 1e4, 210e9, 0.3
    c = hertz_contact(ContactGeometry(radius, radius, radius, radius, young, nu), load)
    reduced = young / (2 * (1 - nu**2))
    a = (3 * load * (radius / 2) / (4 * reduced)) ** (1 / 3)
    assert c.semi_axis_longitudinal_m == pytest.approx(a, rel=1e-9)
    assert c.semi_axis_lateral_m == pytest.approx(a, rel=1e-9)
    assert c.static_penetration_m == pytest.approx(a * a / (radius / 2), rel=1e-9)


@pytest.mark.parametrize("rail_radius", [0.08, 0.3, 2.0])
def test_penetration_equals_the_boussinesq_integral_of_hertz_pressure(rail_radius):
    """delta = 2(1-nu^2)/(pi E) ∫∫ p/rho dA at the centre, integrated numerically."""
    geometry = ContactGeometry(
        rail_transverse_radius_m=rail_radius, wheel_transverse_radius_m=math.inf
    )
    c = hertz_contact(geometry, 45e3)
    a, b = c.semi_axis_longitudinal_m, c.semi_axis_lateral_m
    p0 = 3 * 45e3 / (2 * math.pi * a * b)
    # ∫∫ p/rho dA = p0 a b (pi/4) ∫ dphi / sqrt(a² cos² + b² sin²)
    angular, _ = quad(
        lambda phi: 1 / math.sqrt((a * math.cos(phi)) ** 2 + (b * math.sin(phi)) ** 2),
        0,
        2 * math.pi,
    )
    nu, young = geometry.poisson_ratio, geometry.young_modulus_pa
    delta = 2 * (1 - nu**2) / (math.pi * young) * p0 * a * b * math.pi / 4 * angular
    assert c.static_penetration_m == pytest.approx(delta, rel=1e-7)


def test_ellipse_orientation_follows_the_curvatures():
    # sharp rail head (large transverse curvature): the ellipse is long in the rolling direction
    sharp = hertz_contact(
        ContactGeometry(wheel_transverse_radius_m=math.inf, rail_transverse_radius_m=0.08), 45e3
    )
    assert sharp.semi_axis_longitudinal_m > sharp.semi_axis_lateral_m
    flat = hertz_contact(
        ContactGeometry(wheel_transverse_radius_m=math.inf, rail_transverse_radius_m=5.0), 45e3
    )
    assert flat.semi_axis_longitudinal_m < flat.semi_axis_lateral_m


def test_load_scaling_is_two_thirds():
    law = ContactLaw.from_geometry(ContactGeometry())
    for load in (1e4, 45e3, 1e5):
        c = hertz_contact(ContactGeometry(), load)
        assert law.creep_coefficient(load) == pytest.approx(c.creep_coefficient_n, rel=1e-9)
        assert law.static_penetration(load) == pytest.approx(c.static_penetration_m, rel=1e-9)


def test_direct_creep_coefficient_reproduces_the_geometry():
    c = hertz_contact(ContactGeometry(), 45e3)
    direct = ContactLaw.from_reference(c.creep_coefficient_n, c.static_penetration_m, 45e3)
    geometric = ContactLaw.from_geometry(ContactGeometry())
    assert direct.creep_coefficient(30e3) == pytest.approx(
        geometric.creep_coefficient(30e3), rel=1e-12
    )


def test_reference_contact_is_realistic():
    c = hertz_contact(ContactGeometry(), 45e3)
    assert 3e-3 < c.semi_axis_longitudinal_m < 8e-3 and 3e-3 < c.semi_axis_lateral_m < 8e-3
    assert c.creep_coefficient_n == pytest.approx(7.70e6, rel=2e-3)


KALKER_POINTS = [  # (a/b, nu, C22) from Kalker's Table E.3
    (0.1, 0.0, 2.51),
    (0.5, 0.25, 3.01),
    (1.0, 0.0, 3.40),
    (1.0, 0.25, 3.67),
    (1.0, 0.5, 3.98),
    (1 / 0.5, 0.5, 5.56),
    (1 / 0.2, 0.25, 8.14),
    (10.0, 0.5, 16.0),
    (1 / 0.8, 0.0, 3.65),
]


@pytest.mark.parametrize("a_over_b,nu,expected", KALKER_POINTS)
def test_kalker_c22_at_table_points(a_over_b, nu, expected):
    assert kalker_c22(a_over_b, nu) == pytest.approx(expected, abs=1e-9)


def test_kalker_c22_is_continuous_and_monotonic():
    ratios = np.geomspace(0.1, 10, 2001)
    for nu in (0.0, 0.28, 0.5):
        values = np.array([kalker_c22(r, nu) for r in ratios])
        assert np.all(np.diff(values) > 0)  # C22 grows with a/b
        assert np.max(np.abs(np.diff(values))) < 0.05  # no jump, also across a/b = 1
    # interpolation in nu lies between its neighbours
    assert kalker_c22(2.0, 0.25) < kalker_c22(2.0, 0.3) < kalker_c22(2.0, 0.5)


@pytest.mark.parametrize("a_over_b,nu", [(0.05, 0.3), (20.0, 0.3), (1.0, -0.1), (1.0, 0.6)])
def test_kalker_c22_outside_the_table_is_an_error(a_over_b, nu):
    with pytest.raises(ValueError, match="within|outside"):
        kalker_c22(a_over_b, nu)


def test_shear_modulus_is_the_elastic_relation():
    assert shear_modulus(210e9, 0.3) == pytest.approx(210e9 / 2.6)


@pytest.mark.parametrize(
    "geometry",
    [
        ContactGeometry(wheel_rolling_radius_m=0.0),
        ContactGeometry(wheel_transverse_radius_m=-0.2),  # more concave than the rail is convex
        ContactGeometry(
            wheel_transverse_radius_m=math.inf, rail_transverse_radius_m=math.inf
        ),  # line contact
        ContactGeometry(young_modulus_pa=-1.0),
    ],
)
def test_invalid_geometry_is_a_clear_error(geometry):
    with pytest.raises(ValueError):
        hertz_contact(geometry, 45e3)


@pytest.mark.parametrize("m", [0.0, 1e-12, 1e-3, 0.3, 0.7, 0.99, 1 - 1e-9, 1 - 1e-15])
def test_elliptic_integrals_against_scipy(m):
    from scipy.special import ellipe, ellipk

    k, e = elliptic_integrals(m)
    assert k == pytest.approx(ellipk(m), rel=1e-14) and e == pytest.approx(ellipe(m), rel=1e-14)


def test_kalker_interpolation_is_scipy_pchip_in_log_axis_ratio():
    from scipy.interpolate import PchipInterpolator

    from squeal_ros.model import contact

    x = np.linspace(contact._LOG_AOB[0], contact._LOG_AOB[-1], 301)
    for k in range(3):
        reference = PchipInterpolator(contact._LOG_AOB, contact._C22_TABLE[:, k])(x)
        ours = [
            contact._pchip(contact._LOG_AOB, contact._C22_TABLE[:, k], contact._C22_SLOPES[k], v)
            for v in x
        ]
        assert np.allclose(ours, reference, rtol=1e-14, atol=0)
