"""The Sobol friction draws of the squeal risk (monitor/friction_draws.py), and the risk:
determinism, its limits, the approximate criterion against the coupled one."""

import itertools

import numpy as np
import pytest

from squeal_ros.model.reference import KMH, REFERENCE, TABLE1_RANGES
from squeal_ros.model.stability import analyse_batch
from squeal_ros.monitor import Monitor, Sample
from squeal_ros.monitor.friction_draws import unit_sobol

V, N = REFERENCE.speed_m_s, REFERENCE.load_n
ALPHAS = np.linspace(0.0, 0.03, 31)


def risk_curve(monitor, alphas=ALPHAS):
    """Risk and nominal result at each angle of attack (rad), at the reference speed and load."""
    monitor.update(Sample(1.0, "speed", V))
    monitor.update(Sample(1.0, "load", N))
    assessments = [monitor.update(Sample(1.0, "alpha", float(a))) for a in alphas]
    return np.array([a.risk for a in assessments]), np.array([a.unstable for a in assessments])


def test_sample_set_is_fixed_by_the_seed():
    assert np.array_equal(unit_sobol(256, 0), unit_sobol(256, 0))
    assert not np.array_equal(unit_sobol(256, 0), unit_sobol(256, 1))
    points = unit_sobol(256, 7)
    assert points.shape == (256, 2) and np.all((points >= 0) & (points < 1))
    # low discrepancy: every one of the 16 x 16 cells holds exactly one point
    cells = np.floor(points * 16).astype(int)
    assert len({tuple(c) for c in cells}) == 256
    assert unit_sobol(100, 0).shape == (100, 2)  # any count, without a warning escaping


def test_same_inputs_same_risk(wheel):
    first, _ = risk_curve(Monitor({}, wheel))
    again, _ = risk_curve(Monitor({}, wheel))
    assert np.array_equal(first, again)
    monitor = Monitor({}, wheel)
    repeated, _ = risk_curve(monitor, [0.011] * 5)
    assert len(set(repeated)) == 1
    other_seed, _ = risk_curve(Monitor({"risk.seed": 5}, wheel))
    assert np.abs(other_seed - first).max() < 0.05


def test_risk_limits_and_monotony(wheel):
    risk, _ = risk_curve(Monitor({}, wheel))
    assert np.all((risk >= 0) & (risk <= 1)) and np.all(np.diff(risk) >= 0)
    assert np.all(
        risk[ALPHAS <= 0.006] == 0.0
    )  # far below every alpha_c of the ranges (9-16 mrad)
    assert np.all(risk[ALPHAS >= 0.02] == 1.0)  # far above
    assert np.all(np.isin(risk * 256, np.arange(257)))
    middle = risk[(ALPHAS > 0.009) & (ALPHAS < 0.014)]
    assert np.all((middle > 0) & (middle < 1))


@pytest.mark.parametrize("method", ["approximate", "coupled"])
def test_zero_width_ranges_give_the_nominal_result(wheel, method):
    values = {
        "risk.mu_s_range": [0.4, 0.4],
        "risk.gamma_range_s_per_m": [-0.1, -0.1],
        "risk.method": method,
    }
    alphas = np.concatenate([ALPHAS, 0.0132 + np.linspace(-2e-4, 2e-4, 21)])
    risk, unstable = risk_curve(Monitor(values, wheel), alphas)
    assert set(risk) == {0.0, 1.0}
    assert np.array_equal(risk == 1.0, unstable)


def test_without_draws_the_risk_is_the_nominal_result(wheel):
    risk, unstable = risk_curve(Monitor({"risk.samples": 0}, wheel))
    assert np.array_equal(risk, unstable.astype(float))


def test_ranges_change_at_run_time(wheel):
    monitor = Monitor({}, wheel)
    wide, _ = risk_curve(monitor, [0.011])
    monitor.reconfigure(
        {"risk.gamma_range_s_per_m": [-0.5, -0.4]}
    )  # strong weakening: smaller alpha_c
    strong, _ = risk_curve(monitor, [0.011])
    assert strong[0] > wide[0]


def test_approximate_and_coupled_criteria_agree_on_stability(wheel, contact):
    """Section 4.2: the approximate criterion decides stable / unstable; here over Table 1 and
    alpha 0-30 mrad."""
    grid = np.array(
        list(
            itertools.product(
                np.linspace(0.0, 0.03, 61),
                np.array([10.0, 20.0, 40.0]) * KMH,
                TABLE1_RANGES["load_n"],
                TABLE1_RANGES["mu_s"],
                TABLE1_RANGES["gamma_s_per_m"],
            )
        )
    )
    approximate = analyse_batch(wheel, contact, *grid.T, method="approximate")
    coupled = analyse_batch(wheel, contact, *grid.T, method="coupled")
    assert 0.3 < coupled.unstable.mean() < 0.8
    assert np.mean(approximate.unstable != coupled.unstable) <= 0.001


def test_unscrambled_sobol_dimensions_are_scipy_qmc():
    """The generating matrices of the first two Sobol dimensions equal scipy.stats.qmc.Sobol's
    (unscrambled; scipy takes the points in Gray-code order, point k being our point
    k ^ (k >> 1))."""
    from scipy.stats import qmc

    from squeal_ros.monitor import friction_draws

    index = np.arange(1024)
    ours = np.zeros((index.size, 2), dtype=np.int64)
    for dimension in range(2):
        for j, column in enumerate(friction_draws._columns(dimension)[:10]):
            ours[:, dimension] ^= ((index >> j) & 1) * column
    expected = qmc.Sobol(2, scramble=False).random_base2(10)
    assert np.array_equal(ours[index ^ (index >> 1)] / float(1 << friction_draws._BITS), expected)
