"""Nonlinear time-domain simulation of eq. (9) against the paper's Sections 4.3–4.5.

The paper's claims checked here (reference configuration, f_z = N):
* Section 4.3: from equal initial modal contributions (v_y(0) = 0.1 V_y) the solution settles on a
  creep–slip limit cycle dominated by 0L3, v_y staying between v_yc ≈ 0.038 m/s and V_y ≈ 0.11 m/s;
* Section 4.4: fundamental at 0L3's 1154 Hz, harmonics ~35 dB below the peak, mean creep force
  about 1 % below T_y;
* Section 4.5: favouring 0L4 gives a cycle where 0L4 and 0L6 (2058 and 4130 Hz) coexist;
* below α_c, or with γ = 0, vibrations decay.
Measured with this model: 2nd harmonic −34.3 dB (paper: "more than 35 dB below"), mean force
−1.03 %, 0L3 dominant once settled at ≈ 0.4 s. Which mode wins depends on the initial conditions
(with 'paper' scaled by 0.5 a 0L2 cycle wins) and, that close to the boundary, on the step (0L2
again with h = 50 µs; the default h = 23.9 µs and LSODA agree on 0L3).
"""

import dataclasses
import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from squeal_ros.model.creep import creep_force, critical_creepage, normal_force
from squeal_ros.model.reference import REFERENCE, OperatingPoint
from squeal_ros.model.stability import analyse
from squeal_ros.model.timedomain import (
    default_time_step,
    initial_velocities,
    modal_propagator,
    simulate,
    simulate_batch,
)
from squeal_ros.model.wheel import ModalBasis

BELOW_CRITICAL = dataclasses.replace(REFERENCE, alpha_rad=0.012)  # α_c = 13.2 mrad
CONSTANT_FRICTION = dataclasses.replace(REFERENCE, gamma_s_per_m=0.0)


@pytest.fixture(scope="module")
def runs(wheel, contact):
    """The paper's cases, 1.5 s each, in one batch."""
    cases = {
        "reference": (REFERENCE, "paper"),
        "favour_0L4": (REFERENCE, "mode:0L4"),
        "below_critical": (BELOW_CRITICAL, "paper"),
        "constant_friction": (CONSTANT_FRICTION, "paper"),
    }
    results = simulate_batch(
        wheel, contact, [p for p, _ in cases.values()], 1.5, [i for _, i in cases.values()]
    )
    return dict(zip(cases, results))


def test_propagator_is_the_exact_solution_under_a_linear_force():
    omega, zeta, h = 2 * np.pi * 5222.0, 0.01, 2.4e-5
    wheel = ModalBasis(("m",), [omega / (2 * np.pi)], [2 * zeta], [0.0], [[1.0]], [[0.0]])
    propagator, beta0, beta1 = modal_propagator(wheel, h)
    x0, q0, q1 = np.array([1e-6, 3e-3]), 5.0, -2.0

    def rhs(t, x):
        return [x[1], -2 * zeta * omega * x[1] - omega**2 * x[0] + q0 + (q1 - q0) * t / h]

    exact = solve_ivp(rhs, (0, h), x0, method="DOP853", rtol=1e-13, atol=1e-20).y[:, -1]
    step = x0 @ propagator + q0 * beta0 + q1 * beta1
    np.testing.assert_allclose(step, exact, rtol=1e-9)


def test_initial_conditions(wheel):
    phi_y, _ = wheel.amplitudes(0.0)
    target = 0.1 * REFERENCE.sliding_velocity_m_s
    paper = initial_velocities(wheel, REFERENCE, "paper") * phi_y
    np.testing.assert_allclose(paper, target / wheel.size)
    favoured = initial_velocities(wheel, REFERENCE, "mode:0L4") * phi_y
    assert favoured[wheel.index("0L4")] == pytest.approx(target)
    np.testing.assert_allclose(np.delete(favoured, wheel.index("0L4")), 0.01 * target)
    explicit = np.arange(wheel.size, dtype=float)
    np.testing.assert_array_equal(initial_velocities(wheel, REFERENCE, explicit), explicit)
    for bad in ("mode:0L9", "random", np.ones(3)):
        with pytest.raises(ValueError):
            initial_velocities(wheel, REFERENCE, bad)


def test_reference_settles_on_a_0L3_creep_slip_limit_cycle(runs, contact):
    r, p = runs["reference"], REFERENCE
    assert r.limit_cycle and 0.2 < r.time_to_limit_cycle_s < 1.0  # measured 0.39 s
    assert r.dominant_mode == "0L3" and r.dominant_share >= 0.9
    alpha_c = critical_creepage(p.speed_m_s, p.load_n, p.mu_s, p.gamma_s_per_m, contact)
    v_yc = p.speed_m_s * (p.alpha_rad - alpha_c)
    assert v_yc == pytest.approx(0.038, abs=0.001)
    assert v_yc < r.vy_amplitude_m_s < p.sliding_velocity_m_s  # peak 0.0753 m/s
    # creep (v_y > v_yc) and slip phases both occur in the cycle
    cycle = r.vy_m_s[r.time_s >= r.analysis_start_s]
    assert cycle.max() > v_yc and cycle.min() < -v_yc
    assert r.fundamental_hz == pytest.approx(1154.0, rel=0.01)
    levels = [level for _, level in r.harmonics]
    assert r.harmonics[0][0] == pytest.approx(2 * r.fundamental_hz, rel=1e-3)
    # the paper: "more than 35 dB below the peak"; this model gives −34.3 dB for the 2nd harmonic
    assert -36.0 < levels[0] < -33.0 and max(levels[1:]) < -40.0
    assert r.mean_force_ratio == pytest.approx(0.99, abs=0.003)  # the paper: about −1 %
    assert r.vy_level_db == pytest.approx(20 * np.log10(r.vy_rms_m_s / 1e-9))
    assert abs(r.level_slope_db_s) < 0.1


def test_favouring_0L4_gives_coexisting_0L4_and_0L6(runs, wheel):
    r = runs["favour_0L4"]
    assert r.limit_cycle and r.dominant_mode == "0L4"
    ranked = sorted(r.modal_rms, key=r.modal_rms.get, reverse=True)
    assert ranked[:2] == ["0L4", "0L6"]
    assert (
        r.modal_rms["0L6"] > 10 * r.modal_rms[ranked[2]]
        and r.modal_rms["0L6"] > 0.3 * r.modal_rms["0L4"]
    )
    assert r.fundamental_hz == pytest.approx(2058.0, rel=0.01)
    second_frequency, second_level = r.harmonics[0]  # 0L6, locked to twice the fundamental
    assert second_frequency == pytest.approx(4130.0, rel=0.01) and second_level > -10.0


def test_below_critical_creepage_decays_as_the_linear_analysis_says(runs, wheel, contact):
    r = runs["below_critical"]
    assert not r.limit_cycle
    assert r.level_db[-1] < r.level_db[0] - 100.0
    # late decay: the least stable mode, whose level falls at 2Δ (Δ = 10 Re λ / ln 10, eq. 14)
    slowest = analyse(wheel, contact, BELOW_CRITICAL).max_growth_rate_db_s
    assert r.level_slope_db_s == pytest.approx(2 * slowest, rel=0.05)


def test_constant_friction_does_not_squeal(runs):
    r = runs["constant_friction"]
    assert not r.limit_cycle and r.level_slope_db_s < -5.0
    assert r.level_db[-1] < r.level_db[0] - 10.0


def test_deep_creep_reaches_the_equilibrium_and_stops(wheel, contact):
    point = dataclasses.replace(REFERENCE, alpha_rad=0.005)
    fractions = []
    r = simulate(wheel, contact, point, duration_s=1.5, progress=fractions.append)
    assert r.decayed and not r.limit_cycle and r.simulated_s < 1.0
    assert fractions == sorted(fractions) and fractions[-1] == pytest.approx(
        len(fractions) * fractions[0]
    )
    assert r.level_slope_db_s == pytest.approx(
        2 * analyse(wheel, contact, point).max_growth_rate_db_s, rel=0.02
    )
    json.dumps(r.to_dict(), allow_nan=False)


def test_halving_the_step_changes_the_settled_cycle_by_less_than_1_percent(wheel, contact):
    h = default_time_step(wheel)
    coarse = simulate(wheel, contact, REFERENCE, duration_s=1.0, time_step_s=h)
    fine = simulate(wheel, contact, REFERENCE, duration_s=1.0, time_step_s=h / 2)
    assert (
        coarse.limit_cycle
        and fine.limit_cycle
        and coarse.dominant_mode == fine.dominant_mode == "0L3"
    )
    assert fine.vy_amplitude_m_s == pytest.approx(coarse.vy_amplitude_m_s, rel=0.01)
    assert fine.vy_rms_m_s == pytest.approx(coarse.vy_rms_m_s, rel=0.01)
    assert fine.fundamental_hz == pytest.approx(coarse.fundamental_hz, rel=1e-3)
    assert fine.mean_force_ratio == pytest.approx(coarse.mean_force_ratio, abs=1e-3)


def test_batch_equals_single_runs(wheel, contact, runs):
    columns = {
        "alpha_rad": [0.016, 0.02, 0.024],
        "speed_m_s": [15 / 3.6, 20 / 3.6, 30 / 3.6],
        "load_n": 45e3,
    }
    initial = ["paper", "mode:0L2", "paper"]
    batch = simulate_batch(wheel, contact, columns, duration_s=0.2, initial=initial)
    for k, (b, spec) in enumerate(zip(batch, initial)):
        point = OperatingPoint(
            alpha_rad=columns["alpha_rad"][k], speed_m_s=columns["speed_m_s"][k]
        )
        assert b.operating_point == point
        single = simulate(wheel, contact, point, duration_s=0.2, initial=spec)
        # equal but for round-off (vectorised and scalar code paths), amplified by the unstable
        # dynamics
        np.testing.assert_allclose(
            b.vy_m_s, single.vy_m_s, rtol=0, atol=1e-7 * point.sliding_velocity_m_s
        )
        np.testing.assert_allclose(b.modal_level_db, single.modal_level_db, rtol=0, atol=1e-4)
    # through the whole transient and mode competition of the reference case (1.5 s)
    single, member = (
        simulate(wheel, contact, REFERENCE, duration_s=1.5).to_dict(),
        runs["reference"].to_dict(),
    )
    assert single["dominant_mode"] == member["dominant_mode"]
    assert single["time_to_limit_cycle_s"] == member["time_to_limit_cycle_s"]
    for key in ("vy_amplitude_m_s", "vy_rms_m_s", "fundamental_hz", "mean_force_ratio"):
        assert single[key] == pytest.approx(member[key], rel=1e-8)


def test_opposite_angle_of_attack_mirrors_the_motion(wheel, contact):
    mirrored = dataclasses.replace(REFERENCE, alpha_rad=-REFERENCE.alpha_rad)
    plus, minus = simulate_batch(wheel, contact, [REFERENCE, mirrored], duration_s=0.1)
    # equal up to the Newton tolerance and the one-sided finite differences of the law's slope
    np.testing.assert_allclose(
        minus.vy_m_s, -plus.vy_m_s, rtol=0, atol=1e-6 * REFERENCE.sliding_velocity_m_s
    )
    np.testing.assert_allclose(minus.force_ratio, -plus.force_ratio, rtol=0, atol=1e-6)


def test_vertical_dynamics_without_vertical_amplitudes_is_the_lateral_model(wheel, contact):
    lateral = simulate(wheel, contact, REFERENCE, duration_s=0.1)
    coupled = simulate(wheel, contact, REFERENCE, duration_s=0.1, vertical=True)
    np.testing.assert_array_equal(coupled.normal_force_ratio, 1.0)
    np.testing.assert_allclose(coupled.vy_m_s, lateral.vy_m_s, rtol=0, atol=1e-9)


def test_vertical_dynamics_with_loss_of_contact_against_solve_ivp(contact):
    wheel = ModalBasis(
        ("R0", "0L2", "0L3"),
        [900.0, 447.0, 1154.0],
        [1e-3, 1e-4, 1e-4],
        [0.0],
        [[0.02, 0.109, 0.111]],
        [[0.1, 0.02, -0.03]],
    )
    p, velocities = REFERENCE, np.array([5.0, 0.01, 0.01])
    r = simulate(
        wheel, contact, p, duration_s=0.02, initial=velocities, vertical=True, time_step_s=1.2e-5
    )
    assert (
        np.any(r.normal_force_ratio == 0.0) and r.normal_force_ratio.max() > 1.5
    )  # contact lost, then impacts
    n, (phi_y, phi_z) = wheel.size, wheel.amplitudes(0.0)
    penetration = contact.static_penetration(p.load_n)
    t_y = creep_force(p.load_n, p.alpha_rad, p.speed_m_s, p.mu_s, p.gamma_s_per_m, contact)

    def rhs(t, x):  # eq. (9) with f_z(u_z), first-order state (w, w')
        f_z = normal_force(phi_z @ x[:n], p.load_n, penetration)
        f_y = creep_force(
            f_z,
            p.alpha_rad - phi_y @ x[n:] / p.speed_m_s,
            p.speed_m_s,
            p.mu_s,
            p.gamma_s_per_m,
            contact,
        )
        modal = -wheel.damping * wheel.omega * x[n:] - wheel.omega**2 * x[:n]
        return np.concatenate([x[n:], modal + phi_y * (f_y - t_y) + phi_z * (f_z - p.load_n)])

    x0 = np.concatenate([np.zeros(n), velocities])
    sol = solve_ivp(
        rhs,
        (0, r.time_s[-1]),
        x0,
        method="LSODA",
        max_step=2e-6,
        rtol=1e-10,
        atol=1e-13,
        t_eval=r.time_s,
    )
    reference_vy = phi_y @ sol.y[n:]
    assert np.max(np.abs(r.vy_m_s - reference_vy)) < 0.01 * np.max(np.abs(reference_vy))


def test_summary_is_json_ready(runs):
    for r in runs.values():
        summary = json.loads(json.dumps(r.to_dict(), allow_nan=False))
        assert set(summary["modal_rms"]) == set(r.names)
        assert {
            "limit_cycle",
            "time_to_limit_cycle_s",
            "dominant_mode",
            "fundamental_hz",
            "vy_amplitude_m_s",
            "vy_level_db",
            "mean_force_ratio",
            "harmonics",
        } <= set(summary)
    assert runs["below_critical"].to_dict()["time_to_limit_cycle_s"] is None


def test_invalid_input(wheel, contact):
    with pytest.raises(ValueError):
        simulate(wheel, contact, REFERENCE, duration_s=0.0)
    with pytest.raises(ValueError):
        simulate(wheel, contact, REFERENCE, time_step_s=-1e-5)
    with pytest.raises(ValueError):  # μ(α) ≤ 0 at the equilibrium
        simulate(wheel, contact, dataclasses.replace(REFERENCE, mu_s=0.01, gamma_s_per_m=-1.0))
    with pytest.raises(ValueError):
        simulate_batch(wheel, contact, [REFERENCE, REFERENCE], initial=["paper"])
    with pytest.raises(ValueError):
        simulate_batch(wheel, contact, {"alpha": [0.02]})
