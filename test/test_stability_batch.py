"""batch_eigenvalues (eq. 10 for many points): accuracy against dense eig, and batch invariance
bit for bit."""

import numpy as np
import pytest

from squeal_ros.model import stability
from squeal_ros.model.creep import ContactLinearisation, critical_creepage, linearise
from squeal_ros.model.reference import TABLE1_RANGES
from squeal_ros.model.stability import (
    analyse_batch,
    analyse_point,
    batch_eigenvalues,
    coupled_eigenvalues,
    state_matrix,
)
from squeal_ros.model.wheel import ModalBasis


def table1_points(contact, count=300, seed=7):
    """Operating points over Table 1: α from 0 to 30 mrad, plus α = 0, α near α_c, γ = 0 and
    negative α."""
    rng = np.random.default_rng(seed)

    def uniform(field):
        low, _, high = TABLE1_RANGES[field]
        return rng.uniform(min(low, high), max(low, high), count)

    speed, load, mu, gamma = (
        uniform("speed_m_s"),
        uniform("load_n"),
        uniform("mu_s"),
        uniform("gamma_s_per_m"),
    )
    alpha = rng.uniform(0.0, 0.030, count)
    alpha[:20] = 0.0  # c_yy = K / V, the largest
    gamma[20:40] = 0.0  # no weakening: c_yy > 0 for every α
    alpha_c = critical_creepage(speed[40:80], load[40:80], mu[40:80], gamma[40:80], contact)
    alpha[40:80] = alpha_c * (1.0 + rng.choice([-1e-3, -1e-6, 0.0, 1e-6, 1e-3], 40))  # c_yy ≈ 0
    alpha[80:100] *= -1.0
    return alpha, speed, load, mu, gamma


@pytest.fixture(scope="module")
def points(contact):
    return table1_points(contact)


@pytest.fixture(scope="module")
def lin(contact, points):
    return linearise(*points, contact)


def stack(lin, index):
    return ContactLinearisation(
        *(np.asarray(v)[index] for v in (lin.k_zz, lin.c_yy, lin.k_yz, lin.creep_force))
    )


def amplitudes(wheel, count):
    return wheel.amplitudes(np.zeros(count))


def test_points_cover_every_regime(wheel, lin):
    phi_y, phi_z = amplitudes(wheel, lin.c_yy.size)
    roots = np.linalg.eigvals(state_matrix(wheel, lin, phi_y, phi_z))
    assert (
        np.sum(lin.c_yy * np.sum(wheel.phi_y[0] ** 2) >= wheel.omega.min()) > 50
    )  # creep: strongly coupled
    assert np.sum(np.any(roots.imag == 0, axis=1)) > 30  # overdamped: real roots
    assert np.sum(lin.c_yy < 0) > 50  # slip past α_c
    assert np.sum(np.abs(lin.c_yy) < 1.0) >= 10  # around α_c


def test_agrees_with_dense_eig(wheel, lin):
    phi_y, phi_z = amplitudes(wheel, lin.c_yy.size)
    growth, omega_d = batch_eigenvalues(wheel, lin, phi_y, phi_z)
    dense_growth, dense_omega = coupled_eigenvalues(wheel, lin, phi_y, phi_z)
    assert np.allclose(growth, dense_growth, rtol=1e-7, atol=1e-7)
    assert np.allclose(omega_d, dense_omega, rtol=1e-7, atol=1e-7)


def test_common_case_needs_no_dense_eig(wheel, lin):
    """Φ_z = 0, one Φ_y row: every point of the set is solved on the root locus (Newton, no
    fallback)."""
    locus = stability._root_locus(wheel, 0)
    _, _, solved = stability._locus_eigenvalues(locus, np.asarray(lin.c_yy, dtype=float), 30)
    assert solved.all()


def test_root_locus_is_built_where_needed_and_the_same_in_any_order(wheel, lin):
    """Segments are built on first use; built one group at a time or all at once, the table and
    the roots are the same, bit for bit."""
    u, d, w2 = wheel.phi_y[0], wheel.modal_damping, wheel.omega**2
    c = np.asarray(lin.c_yy, dtype=float)
    lazy = stability._RootLocus(d, w2, u)
    first = stability._locus_eigenvalues(lazy, c[:1], 30)  # one point: only its segment
    assert lazy.built.sum() == 1
    parts = [stability._locus_eigenvalues(lazy, c[k : k + 1], 30) for k in range(c.size)]
    whole = stability._RootLocus(d, w2, u)
    whole.table(whole.nodes)  # every segment at once
    assert whole.built.all()
    together = stability._locus_eigenvalues(whole, c, 30)
    for k, part in enumerate(parts):
        for got, expected in zip(part, together):
            assert np.array_equal(got, expected[k : k + 1], equal_nan=True)
    assert all(np.array_equal(a, b[:1], equal_nan=True) for a, b in zip(first, together))
    lazy.table(lazy.nodes)
    for field in ("left", "scale", "coefficients", "single", "expand", "members", "prices"):
        assert np.array_equal(
            getattr(lazy.table(c), field), getattr(whole.table(c), field), equal_nan=True
        )


def test_tabulate_builds_every_segment_and_changes_no_result(wheel, lin):
    phi_y, phi_z = amplitudes(wheel, lin.c_yy.size)
    stability._LOCUS_CACHE.clear()
    lazy = batch_eigenvalues(wheel, lin, phi_y, phi_z)
    assert not stability._root_locus(wheel, 0).built.all()
    stability.tabulate(wheel)
    assert stability._root_locus(wheel, 0).built.all()
    for got, expected in zip(batch_eigenvalues(wheel, lin, phi_y, phi_z), lazy):
        assert np.array_equal(got, expected)


@pytest.mark.parametrize("c_yy", [0.0, -0.0, 1e-300, 1e12, -1e12])
def test_edge_values_of_the_contact_damping(wheel, c_yy):
    lin = ContactLinearisation(np.zeros(1), np.array([c_yy]), np.zeros(1), np.nan)
    phi_y, phi_z = amplitudes(wheel, 1)
    growth, omega_d = batch_eigenvalues(wheel, lin, phi_y, phi_z)
    dense_growth, dense_omega = coupled_eigenvalues(wheel, lin, phi_y, phi_z)
    assert np.allclose(growth, dense_growth, rtol=1e-7, atol=1e-7)
    assert np.allclose(omega_d, dense_omega, rtol=1e-7, atol=1e-7)
    if c_yy == 0:  # each mode alone: −η ω / 2 ± j ω (1 − η²/4)^½
        assert np.allclose(growth, -0.5 * wheel.modal_damping, rtol=1e-12)
        assert np.allclose(omega_d, wheel.omega * np.sqrt(1 - wheel.damping**2 / 4), rtol=1e-12)


def assert_batch_invariant(function, count, seed=3):
    """function(index) → arrays for the points ``index``: one batch, singles, odd shuffled
    sub-batches agree bit for bit."""
    whole = function(np.arange(count))
    singles = [function(np.array([i])) for i in range(count)]
    for part, expected in enumerate(whole):
        assert np.array_equal(np.concatenate([s[part] for s in singles]), expected, equal_nan=True)
    rng = np.random.default_rng(seed)
    order = rng.permutation(count)
    sizes = rng.choice([1, 3, 5, 7, 17, 31, 257], size=count)
    pieces, start = [], 0
    while start < count:
        pieces.append(order[start : start + sizes[start]])
        start += sizes[start]
    for piece in pieces:
        for part, result in enumerate(function(piece)):
            assert np.array_equal(result, whole[part][piece], equal_nan=True)


def test_batch_invariant_bit_for_bit(wheel, lin):
    phi_y, phi_z = amplitudes(wheel, lin.c_yy.size)
    assert_batch_invariant(
        lambda i: batch_eigenvalues(wheel, stack(lin, i), phi_y[i], phi_z[i]), lin.c_yy.size
    )


@pytest.mark.parametrize("solver", ["secular", "interpolated"])
def test_analyse_batch_invariant_bit_for_bit(wheel, contact, points, solver):
    """Also one point alone, which the interpolated solver takes in Python floats."""

    def analysed(i):
        batch = analyse_batch(wheel, contact, *(p[i] for p in points), solver=solver)
        return batch.growth_rate_db_s, batch.frequency_hz, batch.c_yy

    assert_batch_invariant(analysed, points[0].size)


def offset_wheel(wheel, vertical):
    """The reference wheel tabulated over lateral offsets, with Φ_y varying, and Φ_z = 0 or not."""
    offsets = np.linspace(-0.02, 0.02, 5)
    phi_y = np.array([wheel.phi_y[0] * (1.0 + 2.0 * u) for u in offsets])
    phi_z = (
        np.array([wheel.phi_y[0] * 0.3 * (0.07 + u) / 0.07 for u in offsets])
        if vertical
        else np.zeros_like(phi_y)
    )
    return ModalBasis(
        wheel.names, wheel.natural_frequency_hz, wheel.damping, offsets, phi_y, phi_z
    )


@pytest.mark.parametrize("vertical", [False, True])
def test_offset_dependent_amplitudes(wheel, lin, vertical):
    """Table rows (Φ_z = 0) take the locus, other points dense eig: all agree with dense eig,
    batch invariant."""
    basis = offset_wheel(wheel, vertical)
    count = lin.c_yy.size
    offsets = np.random.default_rng(5).choice([-0.02, -0.013, 0.0, 0.004, 0.01, 0.02], count)
    phi_y, phi_z = basis.amplitudes(offsets)
    growth, omega_d = batch_eigenvalues(basis, lin, phi_y, phi_z)
    dense_growth, dense_omega = coupled_eigenvalues(basis, lin, phi_y, phi_z)
    assert np.allclose(growth, dense_growth, rtol=1e-7, atol=1e-6)
    assert np.allclose(omega_d, dense_omega, rtol=1e-7, atol=1e-6)
    assert_batch_invariant(
        lambda i: batch_eigenvalues(basis, stack(lin, i), phi_y[i], phi_z[i]), count
    )


def test_fallbacks_agree_with_dense(wheel, lin, monkeypatch):
    """No Newton step: every point goes to dense eig; owners not certified: the Hungarian
    algorithm decides."""
    phi_y, phi_z = amplitudes(wheel, lin.c_yy.size)
    dense = coupled_eigenvalues(wheel, lin, phi_y, phi_z)
    assert all(
        np.array_equal(a, b)
        for a, b in zip(batch_eigenvalues(wheel, lin, phi_y, phi_z, max_iterations=0), dense)
    )
    uncertified = stability._optimal_owners
    monkeypatch.setattr(
        stability,
        "_optimal_owners",
        lambda *args: (np.zeros_like(uncertified(*args)[0]), uncertified(*args)[1]),
    )
    for result, expected in zip(batch_eigenvalues(wheel, lin, phi_y, phi_z), dense):
        assert np.allclose(result, expected, rtol=1e-7, atol=1e-7)


SPECIAL_WHEELS = {  # (f Hz, η, Φ_y) per mode
    "one mode": [(800.0, 2e-4, 0.1)],
    "a mode without lateral amplitude": [
        (326.0, 1e-2, 0.07),
        (447.0, 1e-4, 0.0),
        (1154.0, 1e-4, 0.11),
    ],
    "no lateral amplitude": [(326.0, 1e-2, 0.0), (447.0, 1e-4, 0.0)],
    "repeated modes": [(800.0, 1e-4, 0.1), (800.0, 1e-4, 0.05), (1500.0, 1e-4, 0.1)],
    "heavily damped": [(800.0, 1.9, 0.1), (900.0, 1.5, 0.1)],
    "undamped": [(800.0, 0.0, 0.1), (900.0, 0.0, 0.1)],
}


def special_wheel(name):
    """The wheel of SPECIAL_WHEELS ``name`` and a sweep of c_yy over 22 decades, both signs:
    (wheel, lin, phi_y, phi_z)."""
    frequency, eta, phi = np.array(SPECIAL_WHEELS[name]).T
    basis = ModalBasis(
        tuple(f"M{i}" for i in range(frequency.size)),
        frequency,
        eta,
        [0.0],
        [phi],
        [np.zeros_like(phi)],
    )
    c = np.concatenate([[0.0], np.logspace(-2, 9, 300), -np.logspace(-2, 9, 300)])
    lin = ContactLinearisation(np.zeros_like(c), c, np.zeros_like(c), np.nan)
    return (basis, lin, *amplitudes(basis, c.size))


@pytest.mark.parametrize("name", SPECIAL_WHEELS)
def test_special_wheels_agree_with_dense(name):
    basis, lin, phi_y, phi_z = special_wheel(name)
    for result, expected in zip(
        batch_eigenvalues(basis, lin, phi_y, phi_z), coupled_eigenvalues(basis, lin, phi_y, phi_z)
    ):
        assert np.allclose(result, expected, rtol=1e-7, atol=1e-9 * basis.omega.max())


def test_root_locus_read_while_another_thread_builds_waits_for_the_whole_table(
    wheel, lin, monkeypatch
):
    """A thread asking for a segment while another is building it gets the finished table
    (it used to see the segment flagged as built before its table was stored: None)."""
    import threading

    u, d, w2 = wheel.phi_y[0], wheel.modal_damping, wheel.omega**2
    c = np.asarray(lin.c_yy, dtype=float)[:1]
    expected = stability._locus_eigenvalues(stability._RootLocus(d, w2, u), c, 30)
    shared = stability._RootLocus(d, w2, u)
    building, fold_sum = threading.Event(), stability._fold_sum

    def slow_fold_sum(
        x,
    ):  # the table's last step (Σ over the modes' 1-D arrays), slowed down in the builder
        if threading.current_thread() is builder and np.ndim(x) == 1:
            building.set()
            threading.Event().wait(0.05)
        return fold_sum(x)

    results = {}
    builder = threading.Thread(
        target=lambda: results.setdefault("builder", stability._locus_eigenvalues(shared, c, 30))
    )
    monkeypatch.setattr(stability, "_fold_sum", slow_fold_sum)
    builder.start()
    assert building.wait(10)
    results["reader"] = stability._locus_eigenvalues(shared, c, 30)
    builder.join()
    monkeypatch.setattr(stability, "_fold_sum", fold_sum)
    for got in results.values():
        assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(got, expected))


def test_root_locus_shared_by_threads_gives_each_the_single_thread_result(wheel, lin):
    """Threads starting together on an empty locus (as Dask's threaded workers do) each get
    the roots a locus of their own gives, bit for bit, and no half-built table."""
    import threading

    u, d, w2 = wheel.phi_y[0], wheel.modal_damping, wheel.omega**2
    c = np.asarray(lin.c_yy, dtype=float)[:12]
    groups = [c[k::3] for k in range(3)]  # different points, some segments shared
    expected = [
        stability._locus_eigenvalues(stability._RootLocus(d, w2, u), g, 30) for g in groups
    ]
    for _trial in range(3):
        shared = stability._RootLocus(d, w2, u)
        barrier, results, errors = threading.Barrier(len(groups)), [None] * len(groups), []

        # solve reads this trial's barrier, results, shared and errors; its threads are joined
        # before the trial ends, so the late binding B023 warns of never shows
        def solve(k):
            barrier.wait()  # noqa: B023 - threads joined within the trial
            try:
                results[k] = stability._locus_eigenvalues(shared, groups[k], 30)  # noqa: B023
            except Exception as error:  # noqa: BLE001 - reported below
                errors.append(error)  # noqa: B023 - threads joined within the trial

        threads = [threading.Thread(target=solve, args=(k,)) for k in range(len(groups))]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        assert not errors
        for got, want in zip(results, expected):
            assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(got, want))


def assert_within_table_tolerance(result, expected):
    """Roots from the interpolated table against exact ones: within 1e-8 (|λ| + 1), as the table
    is built (_LOCUS_TOL at each interval's midpoint), with a margin for rounding."""
    (growth, omega_d), (exact_growth, exact_omega) = result, expected
    scale = np.hypot(exact_growth, exact_omega) + 1.0
    assert np.all(np.abs(growth - exact_growth) <= 1.5e-8 * scale)
    assert np.all(np.abs(omega_d - exact_omega) <= 1.5e-8 * scale)


def test_interpolated_roots_within_the_table_tolerance(wheel, lin):
    phi_y, phi_z = amplitudes(wheel, lin.c_yy.size)
    interpolated = batch_eigenvalues(wheel, lin, phi_y, phi_z, polish=False)
    assert_within_table_tolerance(interpolated, batch_eigenvalues(wheel, lin, phi_y, phi_z))
    assert_within_table_tolerance(interpolated, coupled_eigenvalues(wheel, lin, phi_y, phi_z))
    table = stability._root_locus(wheel, 0).table(np.asarray(lin.c_yy))
    served = stability._interpolated_eigenvalues(table, np.asarray(lin.c_yy))[2]
    assert served.mean() > 0.95  # nearly every point takes the table's roots as they are


def test_interpolated_roots_batch_invariant_bit_for_bit(wheel, lin):
    """One point (floats and one interval's rows) gives what a batch gives, bit for bit."""
    phi_y, phi_z = amplitudes(wheel, lin.c_yy.size)
    assert_batch_invariant(
        lambda i: batch_eigenvalues(wheel, stack(lin, i), phi_y[i], phi_z[i], polish=False),
        lin.c_yy.size,
    )


def test_points_the_table_does_not_vouch_for_take_newton(wheel):
    """Where an interval is not steady (owners changing, the interpolant missed), the point gets
    the polished roots, bit for bit."""
    locus = stability._root_locus(wheel, 0)
    table = locus.table(locus.nodes)
    unsteady = np.flatnonzero(~table.steady)
    assert unsteady.size  # the reference wheel has some (two real roots merging into a pair)
    right = np.append(table.left[1:], locus.nodes[-1])
    c = 0.5 * (table.left[unsteady] + right[unsteady])
    lin = ContactLinearisation(np.zeros_like(c), c, np.zeros_like(c), np.nan)
    phi_y, phi_z = amplitudes(wheel, c.size)
    assert not stability._interpolated_eigenvalues(table, c)[2].any()
    for polished, interpolated in zip(
        batch_eigenvalues(wheel, lin, phi_y, phi_z),
        batch_eigenvalues(wheel, lin, phi_y, phi_z, polish=False),
    ):
        assert np.array_equal(polished, interpolated)


@pytest.mark.parametrize("name", SPECIAL_WHEELS)
def test_special_wheels_interpolated_within_the_table_tolerance(name):
    basis, lin, phi_y, phi_z = special_wheel(name)
    assert_within_table_tolerance(
        batch_eigenvalues(basis, lin, phi_y, phi_z, polish=False),
        coupled_eigenvalues(basis, lin, phi_y, phi_z),
    )


@pytest.mark.parametrize(
    "method, solver",
    [("coupled", "interpolated"), ("coupled", "secular"), ("approximate", "interpolated")],
)
@pytest.mark.parametrize("offsets", [False, True])
def test_analyse_point_is_the_batch_row_bit_for_bit(
    wheel, contact, points, method, solver, offsets
):
    """One point as floats: the lists are the batch's row, also off the loci (offsets between
    table rows) where analyse_batch does the work."""
    basis = offset_wheel(wheel, vertical=False) if offsets else wheel
    offset = np.random.default_rng(2).choice([-0.02, -0.013, 0.0, 0.01], points[0].size)
    batch = analyse_batch(basis, contact, *points, offset, method=method, solver=solver)
    for i in range(0, points[0].size, 7):
        values = [float(p[i]) for p in points] + [float(offset[i])]
        growth, frequency = analyse_point(basis, contact, *values, method=method, solver=solver)
        assert growth == batch.growth_rate_db_s[i].tolist()
        assert frequency == batch.frequency_hz[i].tolist()
