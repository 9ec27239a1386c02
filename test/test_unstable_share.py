"""The risk kernel (model/unstable_share.py)
against eq. (14) mode by mode and against analyse_batch."""

import numpy as np

from squeal_ros.model.creep import linearise
from squeal_ros.model.stability import analyse_batch, approximate_growth_rates
from squeal_ros.model.unstable_share import instability_limit, unstable_share
from squeal_ros.monitor.friction_draws import FrictionDraws, unit_sobol


def draws(count=64):
    return FrictionDraws(unit_sobol(count, 3), (0.3, 0.5), (-0.5, 0.0))


def points(count, seed=0):
    rng = np.random.default_rng(seed)
    return (
        rng.uniform(0.0, 0.03, count),
        rng.uniform(3.0, 15.0, count),
        rng.uniform(25e3, 65e3, count),
    )


def test_instability_limit_is_where_eq14_first_gives_growth(wheel):
    phi_y, _ = wheel.amplitudes(0.0)
    limit = instability_limit(wheel, phi_y)
    c_yy = limit * np.array([1.5, 1.0001, 0.9999, 0.5, 0.0, -0.5]) + np.array([0, 0, 0, 0, 1e3, 0])
    growing = np.any(approximate_growth_rates(wheel, c_yy, phi_y) > 0, axis=1)
    assert (
        limit < 0
        and np.array_equal(c_yy < limit, growing)
        and growing.tolist() == [True, True, False, False, False, False]
    )
    assert (
        instability_limit(wheel, np.zeros(wheel.size)) == -np.inf
    )  # no mode at the contact: never unstable


def test_unstable_share_counts_the_draws_analyse_batch_finds_unstable(wheel, contact):
    d = draws()
    alpha, speed, load = points(200)
    share = unstable_share(
        wheel, contact, alpha, speed, load, np.zeros(200), d.mu_s[None], d.gamma_s_per_m[None]
    )
    batch = analyse_batch(
        wheel,
        contact,
        np.repeat(alpha, d.count),
        np.repeat(speed, d.count),
        np.repeat(load, d.count),
        np.tile(d.mu_s, 200),
        np.tile(d.gamma_s_per_m, 200),
        0.0,
        "approximate",
    )
    assert np.array_equal(share, batch.unstable.reshape(200, d.count).mean(axis=1))
    assert 0 < np.count_nonzero(share == 0) < np.count_nonzero(share < 1) and np.any(
        (share > 0) & (share < 1)
    )


def test_unstable_share_of_a_point_does_not_depend_on_its_batch(wheel, contact):
    d = draws(256)
    alpha, speed, load = points(300, seed=1)
    offset = np.zeros(300)
    whole = unstable_share(
        wheel, contact, alpha, speed, load, offset, d.mu_s[None], d.gamma_s_per_m[None]
    )
    single = [
        unstable_share(
            wheel,
            contact,
            alpha[k : k + 1],
            speed[k : k + 1],
            load[k : k + 1],
            offset[:1],
            d.mu_s[None],
            d.gamma_s_per_m[None],
        )[0]
        for k in range(300)
    ]
    assert np.array_equal(whole, single)


def test_a_measured_friction_replaces_the_draws(wheel, contact):
    d = draws()
    alpha, speed, load = points(50, seed=2)
    mu = np.full((50, 1), 0.4)
    share = unstable_share(
        wheel, contact, alpha, speed, load, np.zeros(50), mu, d.gamma_s_per_m[None]
    )
    c_yy = linearise(
        alpha[:, None], speed[:, None], load[:, None], 0.4, d.gamma_s_per_m[None], contact
    ).c_yy
    assert np.array_equal(
        share, np.mean(c_yy < instability_limit(wheel, wheel.amplitudes(0.0)[0]), axis=1)
    )
