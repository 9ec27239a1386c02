"""Creep-friction law (eq. 4-8), its linearisation (eq. 11-13) and the critical creepage."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from squeal_ros.model.creep import (
    creep_force,
    critical_creepage,
    friction_coefficient,
    lateral_damping,
    linearise,
    normal_force,
)
from squeal_ros.model.reference import REFERENCE, TABLE1_RANGES

V, N, MU, GAMMA = REFERENCE.speed_m_s, REFERENCE.load_n, REFERENCE.mu_s, REFERENCE.gamma_s_per_m
# alpha, speed (m/s), load (N), mu_s, gamma (s/m): wider than Table 1, positive gamma included
WIDE_POINT = (
    st.floats(-0.05, 0.05),
    st.floats(0.5, 40.0),
    st.floats(1e3, 2e5),
    st.floats(0.1, 0.6),
    st.floats(-2.0, 0.5),
)


def lateral_force(contact, alpha, v_y=0.0, u_z=0.0, speed=V, load=N, mu_s=MU, gamma=GAMMA):
    """f_y as a function of the contact velocity and vertical displacement (eq. 1, 4-7)."""
    f_z = normal_force(u_z, load, contact.static_penetration(load))
    return creep_force(f_z, alpha - v_y / speed, speed, mu_s, gamma, contact)


@pytest.mark.parametrize("alpha", [-0.02, -0.005, 0.001, 0.0132, 0.02, 0.05])
def test_linearisation_matches_finite_differences(contact, alpha):
    lin = linearise(alpha, V, N, MU, GAMMA, contact)
    h_v, h_u = 1e-7, 1e-10
    c_yy = -(lateral_force(contact, alpha, v_y=h_v) - lateral_force(contact, alpha, v_y=-h_v)) / (
        2 * h_v
    )
    k_yz = -(lateral_force(contact, alpha, u_z=h_u) - lateral_force(contact, alpha, u_z=-h_u)) / (
        2 * h_u
    )
    delta = contact.static_penetration(N)
    k_zz = -(normal_force(h_u, N, delta) - normal_force(-h_u, N, delta)) / (2 * h_u)
    assert float(lin.c_yy) == pytest.approx(c_yy, rel=1e-5, abs=1e-3)
    assert float(lin.k_yz) == pytest.approx(k_yz, rel=1e-5, abs=1.0)
    assert float(lin.k_zz) == pytest.approx(k_zz, rel=1e-6)
    assert float(lin.creep_force) == pytest.approx(lateral_force(contact, alpha), rel=1e-12)


@settings(max_examples=100, deadline=None)
@given(*WIDE_POINT)
def test_lateral_damping_is_linearise_c_yy_bit_for_bit(contact, alpha, speed, load, mu_s, gamma):
    """The risk (lateral_damping over the draws) and the nominal analysis (linearise) share c_yy
    exactly on arrays, also broadcast."""
    expected = float(linearise(np.array([alpha]), speed, load, mu_s, gamma, contact).c_yy[0])
    assert lateral_damping(alpha, speed, load, mu_s, gamma, contact) == expected
    draws = lateral_damping(
        np.full((2, 1), alpha),
        np.full((2, 1), speed),
        np.full((2, 1), load),
        np.array([[mu_s, 0.3]]),
        np.array([[gamma, -0.1]]),
        contact,
    )
    assert draws[0, 0] == draws[1, 0] == expected


def test_load_scaling_is_the_same_for_a_scalar_and_an_array(contact):
    """K(N) and δ_s(N) of one load alone and inside an array agree bit for bit (at 143 482.8 N,
    cbrt(N) ** 2 differs in the last bit between a scalar, where ** is pow(), and an array)."""
    load = 143482.8
    for law in (contact.creep_coefficient, contact.static_penetration):
        assert law(load) == law(np.array([load, 45e3]))[0] == law(np.full((2, 1), load))[0, 0]
    assert (
        lateral_damping(0.02, 5.0, load, 0.4, -0.1, contact)
        == lateral_damping(
            np.full((2, 1), 0.02),
            np.full((2, 1), 5.0),
            np.full((2, 1), load),
            np.array([[0.4, 0.3]]),
            np.array([[-0.1, -0.2]]),
            contact,
        )[0, 0]
    )


def test_law_is_odd_and_saturates(contact):
    xi = np.linspace(-0.05, 0.05, 101)
    forces = creep_force(N, xi, V, MU, GAMMA, contact)
    assert np.allclose(forces, -forces[::-1], rtol=0, atol=1e-9)
    assert np.all(np.abs(forces) <= friction_coefficient(xi, V, MU, GAMMA) * N + 1e-9)
    # small creepage: linear creep theory, slope K
    assert creep_force(N, 1e-8, V, MU, GAMMA, contact) / 1e-8 == pytest.approx(
        contact.creep_coefficient(N), rel=1e-5
    )


def test_loss_of_contact_removes_both_forces(contact):
    delta = contact.static_penetration(N)
    assert normal_force(1.5 * delta, N, delta) == 0.0
    assert creep_force(0.0, 0.02, V, MU, GAMMA, contact) == 0.0
    assert normal_force(0.0, N, delta) == pytest.approx(N)


def test_reference_critical_creepage_is_13_2_mrad(contact):
    assert 1e3 * critical_creepage(V, N, MU, GAMMA, contact) == pytest.approx(13.2, abs=0.1)


def test_critical_creepage_is_where_c_yy_changes_sign(contact):
    for speed, load, mu_s, gamma in [
        (V, N, MU, GAMMA),
        (2.0, 25e3, 0.3, -0.5),
        (11.1, 62.5e3, 0.5, -0.05),
        (20.0, 1e5, 0.3, -2.0),
    ]:
        root = brentq(
            # brentq calls it within this iteration, with this iteration's values
            lambda a: float(linearise(a, speed, load, mu_s, gamma, contact).c_yy),  # noqa: B023
            1e-6,
            0.1,
            xtol=1e-16,
        )
        assert critical_creepage(speed, load, mu_s, gamma, contact) == pytest.approx(
            root, rel=1e-10
        )
        below, above = (
            float(linearise(root * f, speed, load, mu_s, gamma, contact).c_yy) for f in (0.9, 1.1)
        )
        assert below > 0 > above


def test_constant_friction_has_no_critical_creepage(contact):
    assert math.isnan(critical_creepage(V, N, MU, 0.0, contact))
    assert np.all(
        np.asarray(linearise(np.linspace(-0.05, 0.05, 11), V, N, MU, 0.0, contact).c_yy) > 0
    )


def test_critical_creepage_vectorises(contact):
    speeds = np.array([2.0, V, 11.0])
    values = critical_creepage(speeds, N, MU, np.array([GAMMA, 0.0, GAMMA]), contact)
    assert values.shape == (3,) and math.isnan(values[1])
    assert values[0] == pytest.approx(critical_creepage(2.0, N, MU, GAMMA, contact), rel=1e-14)


def test_negative_angle_keeps_the_sign(contact):
    plus, minus = (
        linearise(0.02, V, N, MU, GAMMA, contact),
        linearise(-0.02, V, N, MU, GAMMA, contact),
    )
    assert float(minus.creep_force) == pytest.approx(-float(plus.creep_force))
    assert float(minus.c_yy) == pytest.approx(float(plus.c_yy))
    assert float(minus.k_yz) == pytest.approx(-float(plus.k_yz))


def test_saturated_damping_tends_to_gamma_n(contact):
    # deep in saturation c_yy -> gamma N (Section 3.5)
    assert float(linearise(0.2, V, N, 0.9, GAMMA, contact).c_yy) == pytest.approx(
        GAMMA * N, rel=1e-3
    )


# Table 6: alpha_c falls with V_x and |gamma|, rises with N and mu_s
_speed = st.floats(*(TABLE1_RANGES["speed_m_s"][i] for i in (0, 2)))
_load = st.floats(TABLE1_RANGES["load_n"][0], TABLE1_RANGES["load_n"][2])
_mu = st.floats(0.3, 0.5)
_gamma = st.floats(-0.5, -0.05)
_factor = st.floats(1.01, 1.5)


@settings(max_examples=200, deadline=None)
@given(_speed, _load, _mu, _gamma, _factor)
def test_table6_trends_of_the_critical_angle(contact, speed, load, mu_s, gamma, factor):
    base = critical_creepage(speed, load, mu_s, gamma, contact)
    assert critical_creepage(speed * factor, load, mu_s, gamma, contact) < base
    assert critical_creepage(speed, load, mu_s, gamma * factor, contact) < base
    assert critical_creepage(speed, load * factor, mu_s, gamma, contact) > base
    assert critical_creepage(speed, load, mu_s * factor, gamma, contact) > base


@settings(max_examples=200, deadline=None)
@given(*WIDE_POINT)
def test_one_point_in_floats_is_the_array_result_bit_for_bit(
    contact, alpha, speed, load, mu_s, gamma
):
    """One point (floats) takes Python arithmetic and numpy's functions on floats: the same
    operations as in an array, so the same bits."""
    point = linearise(alpha, speed, load, mu_s, gamma, contact)
    arrays = linearise(np.array([alpha, 0.01]), speed, load, mu_s, gamma, contact)
    for name in ("k_zz", "c_yy", "k_yz", "creep_force"):
        value = getattr(point, name)
        assert isinstance(value, float)
        assert value == np.ravel(getattr(arrays, name))[0], name
    alpha_c = critical_creepage(speed, load, mu_s, gamma, contact)
    expected = critical_creepage(np.array([speed, 5.0]), load, mu_s, gamma, contact)[0]
    assert isinstance(alpha_c, float)
    assert np.array_equal(alpha_c, expected, equal_nan=True)


def test_one_point_where_math_raises_takes_numpys_inf_and_nan(contact):
    """Speed 0 divides by zero: a float point gives numpy's inf/NaN, not ZeroDivisionError."""
    with np.errstate(divide="ignore", invalid="ignore"):  # numpy's own warnings for arrays
        point = linearise(0.01, 0.0, N, MU, GAMMA, contact)
        arrays = linearise(np.array([0.01]), 0.0, N, MU, GAMMA, contact)
    for name in ("k_zz", "c_yy", "k_yz", "creep_force"):
        expected = np.ravel(getattr(arrays, name))[0]
        assert np.array_equal(getattr(point, name), expected, equal_nan=True), name
    assert math.isnan(critical_creepage(0.0, N, MU, GAMMA, contact))
