"""Linear stability (eq. 10, 14, 15, Appendix B) against the paper and independent derivations."""

import itertools
from dataclasses import replace

import numpy as np
import pytest

from squeal_ros.model.creep import linearise
from squeal_ros.model.reference import REFERENCE, TABLE1_RANGES, OperatingPoint
from squeal_ros.model.stability import (
    analyse,
    analyse_batch,
    approximate_critical_damping,
    coupled_eigenvalues,
    loop_gain_crossing,
    loop_gains,
)
from squeal_ros.model.wheel import ModalBasis

TABLE3 = {  # mode: (f Hz, eta_c % at |gamma|N min, reference, max)
    "0L0": (326, 0.31, 1.12, 7.80),
    "0L1": (239, 0.92, 3.31, 22.96),
    "0L2": (447, 0.53, 1.91, 13.24),
    "0L3": (1154, 0.21, 0.76, 5.28),
    "0L4": (2058, 0.12, 0.43, 2.98),
    "0L5": (3066, 0.08, 0.29, 1.98),
    "0L6": (4130, 0.06, 0.21, 1.44),
    "0L7": (5222, 0.04, 0.16, 1.10),
}
TABLE4_REFERENCE = [3.0, 69.9, 109.9, 112.2, 111.6, 109.2, 105.2, 99.7]  # dB/s, 0L0..0L7


@pytest.mark.parametrize(
    "column,gamma_load", [(1, 0.05 * 25e3), (2, 0.1 * 45e3), (3, 0.5 * 62.5e3)]
)
def test_table3_critical_damping_factors(wheel, column, gamma_load):
    phi_y, _ = wheel.amplitudes(0.0)
    eta_c = approximate_critical_damping(wheel, -gamma_load, 1.0, phi_y)
    for i, name in enumerate(wheel.names):
        assert np.round(100 * eta_c[i], 2) == pytest.approx(TABLE3[name][column], abs=1e-9), name
        assert wheel.natural_frequency_hz[i] == TABLE3[name][0]


def test_table4_reference_growth_rates(wheel, contact):
    result = analyse(wheel, contact, REFERENCE, "approximate")
    for computed, published in zip(result.growth_rate_db_s, TABLE4_REFERENCE):
        assert abs(computed - published) <= max(0.03 * abs(published), 1.5)
    assert result.predicted_mode == "0L3"  # in italics in Table 4


def test_reference_critical_angle(wheel, contact):
    assert 1e3 * analyse(wheel, contact, REFERENCE).alpha_c_rad == pytest.approx(13.2, abs=0.1)


@pytest.mark.parametrize("field", ["alpha_rad", "speed_m_s", "load_n", "mu_s", "gamma_s_per_m"])
@pytest.mark.parametrize("end", [0, 2])
def test_coupled_and_approximate_agree_without_vertical_dynamics(wheel, contact, field, end):
    point = replace(REFERENCE, **{field: TABLE1_RANGES[field][end]})
    coupled, approximate = (
        analyse(wheel, contact, point, "coupled"),
        analyse(wheel, contact, point, "approximate"),
    )
    difference = np.abs(coupled.growth_rate_db_s - approximate.growth_rate_db_s)
    if field == "gamma_s_per_m" and end == 2:
        # |gamma| = 0.5 s/m: c_yy ≈ -22 kN s/m couples the low modes through the rank-1 damping
        # (about 10 dB/s on 500 dB/s); the criterion still ranks the modes alike.
        assert np.all(difference < 0.035 * np.abs(approximate.growth_rate_db_s))
    else:
        assert np.max(difference) < 1.0
    assert coupled.predicted_mode == approximate.predicted_mode


def test_modes_are_matched_by_participation_not_frequency_order(wheel, contact):
    result = analyse(wheel, contact, REFERENCE, "coupled")
    assert np.allclose(
        result.frequency_hz, wheel.natural_frequency_hz, rtol=2e-3
    )  # 0L1 (239 Hz) stays 0L1


def single_mode_eigenvalue(eta, frequency_hz, phi_y, c_yy):
    """Root of s^2 + (eta w + phi^2 c) s + w^2 = 0 with positive imaginary part."""
    w = 2 * np.pi * frequency_hz
    b = eta * w + phi_y**2 * c_yy
    return (-b + np.sqrt(complex(b * b - 4 * w * w))) / 2


def test_one_mode_wheel_has_the_closed_form_eigenvalue(contact):
    wheel = ModalBasis(("A",), [800.0], [2e-4], [0.0], [[0.1]], [[0.0]])
    lin = linearise(0.02, REFERENCE.speed_m_s, REFERENCE.load_n, 0.4, -0.1, contact)
    growth, omega = coupled_eigenvalues(wheel, lin, np.array([0.1]), np.array([0.0]))
    expected = single_mode_eigenvalue(2e-4, 800.0, 0.1, float(lin.c_yy))
    assert growth[0] == pytest.approx(expected.real, rel=1e-9)
    assert omega[0] == pytest.approx(expected.imag, rel=1e-9)


def close_mode_wheel(order):
    """Two modes 1 Hz apart, one strongly and one weakly coupled to the contact."""
    modes = [("strong", 1000.0, 0.11), ("weak", 1001.0, 0.01)]
    modes = [modes[i] for i in order]
    return ModalBasis(
        tuple(m[0] for m in modes),
        [m[1] for m in modes],
        [1e-4, 1e-4],
        [0.0],
        [[m[2] for m in modes]],
        [[0.0, 0.0]],
    )


@pytest.mark.parametrize("order", [(0, 1), (1, 0)])
def test_close_modes_keep_their_identity(contact, order):
    wheel = close_mode_wheel(order)
    result = analyse(wheel, contact, REFERENCE, "coupled")
    batch = analyse_batch(
        wheel, contact, REFERENCE.alpha_rad, REFERENCE.speed_m_s, REFERENCE.load_n, 0.4, -0.1
    )
    strong, weak = wheel.index("strong"), wheel.index("weak")
    assert result.predicted_mode == "strong"
    assert result.growth_rate_db_s[strong] > 50 > result.growth_rate_db_s[weak]
    assert np.allclose(batch.growth_rate_db_s[0], result.growth_rate_db_s, atol=1e-6)


def vertical_wheel(wheel, scale=0.3):
    """The reference wheel with synthetic vertical amplitudes growing with the lateral offset."""
    offsets = np.linspace(-0.02, 0.02, 5)
    phi_y = np.repeat(wheel.phi_y, len(offsets), axis=0)
    phi_z = np.array([wheel.phi_y[0] * scale * (0.07 + u) / 0.07 for u in offsets])
    return ModalBasis(
        wheel.names, wheel.natural_frequency_hz, wheel.damping, offsets, phi_y, phi_z
    )


@pytest.mark.parametrize("scale", [0.3, 1.0])
@pytest.mark.parametrize("offset", [-0.02, 0.0, 0.01, 0.02])
def test_constant_friction_never_squeals(wheel, contact, scale, offset):
    """Section 4.2 / Appendix B: no mode-coupling instability with gamma = 0, even off-centre."""
    synthetic = vertical_wheel(wheel, scale)
    for alpha in (0.005, 0.02, 0.05):
        point = replace(REFERENCE, alpha_rad=alpha, gamma_s_per_m=0.0, lateral_offset_m=offset)
        result = analyse(synthetic, contact, point, "coupled")
        assert not result.is_unstable and result.predicted_mode is None


def test_vertical_dynamics_change_the_coupled_result(wheel, contact):
    synthetic = vertical_wheel(wheel, 0.3)
    point = replace(REFERENCE, lateral_offset_m=0.02)
    coupled, approximate = (
        analyse(synthetic, contact, point, "coupled"),
        analyse(synthetic, contact, point, "approximate"),
    )
    assert np.max(np.abs(coupled.growth_rate_db_s - approximate.growth_rate_db_s)) > 1.0
    # the approximate criterion still decides stable versus unstable for the lightly damped
    # 0Ln modes, n >= 2 (Section 4.2); with these made-up vertical amplitudes the 1 %-damped
    # 0L0 and 0L1 are stabilised by the vertical coupling.
    assert np.array_equal(coupled.unstable[2:], approximate.unstable[2:])


def random_points(count, seed=1):
    rng = np.random.default_rng(seed)
    return dict(
        alpha_rad=rng.uniform(-0.03, 0.03, count),
        speed_m_s=rng.uniform(1.0, 12.0, count),
        load_n=rng.uniform(25e3, 62.5e3, count),
        mu_s=rng.uniform(0.3, 0.5, count),
        gamma_s_per_m=rng.uniform(-0.5, 0.0, count),
        lateral_offset_m=rng.uniform(-0.02, 0.02, count),
    )


@pytest.mark.parametrize("method", ["coupled", "approximate"])
@pytest.mark.parametrize("vertical", [False, True])
def test_batch_equals_single_points(wheel, contact, method, vertical):
    basis = vertical_wheel(wheel) if vertical else wheel
    points = random_points(300)
    batch = analyse_batch(basis, contact, *points.values(), method=method)
    for i in range(0, 300, 3):
        single = analyse(
            basis, contact, OperatingPoint(*(float(v[i]) for v in points.values())), method
        )
        assert np.allclose(
            batch.growth_rate_db_s[i], single.growth_rate_db_s, rtol=1e-7, atol=1e-6
        )
        assert np.allclose(batch.frequency_hz[i], single.frequency_hz, rtol=1e-7, atol=1e-6)
        assert batch.unstable[i] == single.is_unstable
        expected_alpha_c = np.nan if single.alpha_c_rad is None else single.alpha_c_rad
        assert np.allclose(batch.alpha_c_rad[i], expected_alpha_c, equal_nan=True)


def test_growth_rate_sign_agrees_with_stable_prediction(wheel, contact):
    below = analyse(wheel, contact, replace(REFERENCE, alpha_rad=0.010))
    assert not below.is_unstable and below.predicted_frequency_hz is None
    assert np.all(below.critical_damping == 0)  # c_yy > 0 below alpha_c: no damping is too little


def test_loop_gain_without_vertical_dynamics_is_the_lateral_mobility(wheel, contact):
    lin = linearise(0.02, REFERENCE.speed_m_s, REFERENCE.load_n, 0.4, -0.1, contact)
    phi_y, phi_z = wheel.amplitudes(0.0)
    omega = np.linspace(100, 40000, 50)
    h, h1, h2 = loop_gains(wheel, lin, phi_y, phi_z, omega)
    receptance = 1 / (
        -(omega[:, None] ** 2) + 1j * omega[:, None] * wheel.modal_damping + wheel.omega**2
    )
    h_yy = 1j * omega * (receptance * phi_y**2).sum(axis=1)
    assert np.allclose(h1, 0) and np.allclose(h, -float(lin.c_yy) * h_yy)


@pytest.mark.parametrize("offset", [-0.02, 0.0, 0.01])
@pytest.mark.parametrize("gamma", [-0.1, 0.0])
def test_nyquist_crossing_agrees_with_the_eigenvalues(wheel, contact, offset, gamma):
    """Appendix B: a mode is unstable where Re H > 1 at the frequency where Im H = 0 near it."""
    synthetic = vertical_wheel(wheel)
    point = replace(REFERENCE, lateral_offset_m=offset, gamma_s_per_m=gamma)
    lin = linearise(
        point.alpha_rad, point.speed_m_s, point.load_n, point.mu_s, point.gamma_s_per_m, contact
    )
    phi_y, phi_z = synthetic.amplitudes(offset)
    result = analyse(synthetic, contact, point, "coupled")
    for mode in range(2, synthetic.size):  # the 0Ln modes with n >= 2 (lightly damped)
        crossing = loop_gain_crossing(synthetic, lin, phi_y, phi_z, mode)
        real = (
            -np.inf
            if crossing is None
            else loop_gains(synthetic, lin, phi_y, phi_z, crossing)[0].real
        )
        assert (real > 1) == bool(result.unstable[mode]), synthetic.names[mode]


def test_nyquist_crossing_without_vertical_dynamics_is_at_the_mode(wheel, contact):
    lin = linearise(0.02, REFERENCE.speed_m_s, REFERENCE.load_n, 0.4, -0.1, contact)
    phi_y, phi_z = wheel.amplitudes(0.0)
    result = analyse(wheel, contact, REFERENCE, "coupled")
    for mode in range(2, wheel.size):
        crossing = loop_gain_crossing(wheel, lin, phi_y, phi_z, mode)
        assert crossing / (2 * np.pi) == pytest.approx(result.frequency_hz[mode], rel=1e-3)


def test_unknown_method_is_an_error(wheel, contact):
    with pytest.raises(ValueError, match="approximate, coupled"):
        analyse(wheel, contact, REFERENCE, "exact")
    with pytest.raises(ValueError, match="interpolated, secular, dense"):
        analyse(wheel, contact, REFERENCE, solver="eig")


@pytest.mark.parametrize("vertical", [False, True])
def test_one_point_solvers_agree(wheel, contact, vertical):
    """analyse's solvers: the interpolated table (the default), the table polished by Newton, and
    dense eig; with vertical amplitudes the first two fall back to dense eig."""
    basis = vertical_wheel(wheel) if vertical else wheel
    points = random_points(40, seed=11)
    for i in range(40):
        point = OperatingPoint(*(float(v[i]) for v in points.values()))
        results = {
            solver: analyse(basis, contact, point, solver=solver)
            for solver in ("interpolated", "secular", "dense")
        }
        exact = results["dense"]
        scale = np.hypot(exact.growth_rate_db_s, 10 * exact.frequency_hz) + 1.0
        for solver, result in results.items():
            assert np.all(
                np.abs(result.growth_rate_db_s - exact.growth_rate_db_s) <= 1e-7 * scale
            ), solver
            assert np.allclose(result.frequency_hz, exact.frequency_hz, rtol=1e-7), solver
            assert result.alpha_c_rad == exact.alpha_c_rad
            assert result.linearisation == exact.linearisation
        if vertical:
            assert np.array_equal(results["interpolated"].growth_rate_db_s, exact.growth_rate_db_s)


@pytest.mark.parametrize("modes", [1, 2, 3])
def test_root_owners_maximise_the_total_log_participation_as_brute_force_finds(modes):
    from squeal_ros.model.stability import _assign_owners

    rng = np.random.default_rng(modes)
    share = rng.dirichlet(np.ones(modes), size=(40, 2 * modes))  # (points, 2n roots, n modes)
    share[::4] = np.repeat(np.eye(modes), 2, axis=0) * 0.9 + 0.1 / modes  # argmax already two each
    owners = _assign_owners(share)
    labellings = set(itertools.permutations(np.repeat(np.arange(modes), 2).tolist()))
    for point, owner in zip(share, owners):
        assert np.bincount(owner, minlength=modes).tolist() == [2] * modes
        best = max(
            sum(np.log(point[root, mode]) for root, mode in enumerate(labels))
            for labels in labellings
        )
        chosen = sum(np.log(point[root, mode]) for root, mode in enumerate(owner))
        assert chosen == pytest.approx(best, rel=1e-12, abs=1e-12)
