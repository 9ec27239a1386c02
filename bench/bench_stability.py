"""Benchmark of the linear stability analysis (prints figures; no thresholds).

Eigenvalues of eq. (10) for the 8-mode reference wheel: `batch_eigenvalues` (root locus
and Newton; and without Newton, the interpolated table) against dense
`coupled_eigenvalues`, side by side in one run, for 10^4 points (half alpha 0-10 mrad,
the creep regime; half 15-30 mrad, slip) and for single points (latency of one call,
cycling over points of the same mix); medians. Then the single-point latency of `analyse`
with each solver (8-mode reference and 40-mode synthetic wheels; beside it, dense eig of
the state matrix alone), and `analyse_batch` over 10^4 random points against a loop of
`analyse` calls.

    python bench/bench_stability.py
"""

import functools
import platform
import time

import numpy as np

from squeal_ros.model import stability
from squeal_ros.model.contact import ContactGeometry, ContactLaw
from squeal_ros.model.creep import ContactLinearisation, linearise
from squeal_ros.model.reference import KMH, REFERENCE, OperatingPoint
from squeal_ros.model.stability import (
    SOLVERS,
    analyse,
    analyse_batch,
    batch_eigenvalues,
    coupled_eigenvalues,
)
from squeal_ros.model.wheel import ModalBasis
from squeal_ros.wheel_file import load_wheel


def synthetic_wheel(count, seed=3):
    rng = np.random.default_rng(seed)
    frequencies = np.sort(rng.uniform(200, 6000, count))
    return ModalBasis(
        tuple(f"M{i}" for i in range(count)),
        frequencies,
        np.full(count, 1e-4),
        [0.0],
        [rng.uniform(0.02, 0.12, count)],
        [rng.uniform(-0.03, 0.03, count)],
    )


def latency(function, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return np.median(times), np.percentile(times, 99)


def random_points(count, seed=0):
    rng = np.random.default_rng(seed)
    return (
        rng.uniform(0.0, 0.03, count),
        rng.uniform(2.0, 12.0, count),
        rng.uniform(25e3, 62.5e3, count),
        rng.uniform(0.3, 0.5, count),
        rng.uniform(-0.5, -0.05, count),
    )


def regime_mix(count, seed=4):
    """Half creep (alpha 0-10 mrad), half slip (15-30 mrad); other parameters over Table 1."""
    rng = np.random.default_rng(seed)
    alpha = np.concatenate(
        [rng.uniform(0.0, 0.010, count // 2), rng.uniform(0.015, 0.030, count - count // 2)]
    )
    return (
        alpha,
        rng.uniform(10 * KMH, 40 * KMH, count),
        rng.uniform(25e3, 62.5e3, count),
        rng.uniform(0.3, 0.5, count),
        rng.uniform(-0.5, -0.05, count),
    )


def eigenvalue_benchmark(wheel, contact, count=10_000, runs=7, singles=300, rounds=7):
    lin = linearise(*regime_mix(count), contact)
    phi_y, phi_z = wheel.amplitudes(np.zeros(count))
    stability._LOCUS_CACHE.clear()
    start = time.perf_counter()
    locus = stability._root_locus(wheel, 0)
    locus.table(locus.nodes)
    print(
        f"root locus of the 8-mode wheel, all {locus.built.size} segments "
        "(built where points need them): "
        f"{time.perf_counter() - start:.2f} s"
    )
    solvers = {
        "batch_eigenvalues": batch_eigenvalues,
        "batch_eigenvalues(polish=False) (interpolated)": functools.partial(
            batch_eigenvalues, polish=False
        ),
        "coupled_eigenvalues (dense)": coupled_eigenvalues,
    }
    one = [
        ContactLinearisation(
            *(np.asarray(v)[i : i + 1] for v in (lin.k_zz, lin.c_yy, lin.k_yz, lin.creep_force))
        )
        for i in np.linspace(0, count - 1, singles).astype(int)
    ]
    batch = {name: [] for name in solvers}
    single = {name: [] for name in solvers}
    for _ in range(max(runs, rounds)):  # interleaved, so that both see the same machine load
        for name, solver in solvers.items():
            start = time.perf_counter()
            solver(wheel, lin, phi_y, phi_z)
            batch[name].append((time.perf_counter() - start) / count)
            for point in one:
                start = time.perf_counter()
                solver(wheel, point, phi_y[:1], phi_z[:1])
                single[name].append(time.perf_counter() - start)
    for name in solvers:
        print(
            f"{name}: batch of {count} points (half creep, half slip) "
            f"{1e6 * np.median(batch[name]):.2f} us/point; "
            f"one point per call {1e6 * np.median(single[name]):.0f} us "
            f"(p99 {1e6 * np.percentile(single[name], 99):.0f} us)"
        )
    fast, interpolated, dense = (np.median(batch[name]) for name in solvers)
    print(
        f"batch speed-up over dense eig: {dense / fast:.1f}x (Newton), "
        f"{dense / interpolated:.1f}x (interpolated)"
    )


def main():
    print(
        f"machine: {platform.machine()}, {platform.python_implementation()} "
        f"{platform.python_version()}, "
        f"numpy {np.__version__}"
    )
    contact = ContactLaw.from_geometry(ContactGeometry())
    wheels = {
        "8-mode reference": load_wheel("metro_0p85.yaml"),
        "40-mode synthetic": synthetic_wheel(40),
    }
    eigenvalue_benchmark(wheels["8-mode reference"], contact)
    for label, wheel in wheels.items():
        p = REFERENCE
        lin = linearise(p.alpha_rad, p.speed_m_s, p.load_n, p.mu_s, p.gamma_s_per_m, contact)
        matrix = stability.state_matrix(wheel, lin, *wheel.amplitudes(p.lateral_offset_m))
        # the dense eig: what analyse cannot do without.  latency() calls each lambda here within
        # this iteration, so the loop variables they read are current (B023 does not apply)
        eig, _ = latency(lambda: np.linalg.eig(matrix), 3000)  # noqa: B023
        cases = [("coupled", solver) for solver in SOLVERS] + [("approximate", "interpolated")]
        for method, solver in cases:
            analyse(wheel, contact, REFERENCE, method, solver)
            median, p99 = latency(
                lambda: analyse(wheel, contact, REFERENCE, method, solver),  # noqa: B023
                3000,
            )
            print(
                f"single point, {label}, {method}"
                + (f" ({solver})" if method == "coupled" else "")
                + f": median {1e6 * median:.0f} us, p99 {1e6 * p99:.0f} us"
                + (
                    f" (dense eig of the {matrix.shape[0]}x{matrix.shape[0]} state matrix alone: "
                    f"median {1e6 * eig:.0f} us)"
                    if solver == "dense"
                    else ""
                )
            )
    wheel = wheels["8-mode reference"]
    count, loop_count = 10_000, 2_000
    mixed = random_points(count)
    past = (np.random.default_rng(1).uniform(0.018, 0.03, count),) + random_points(count, seed=2)[
        1:
    ]
    for label, points in (
        ("mixed (alpha 0-30 mrad)", mixed),
        ("past alpha_c (alpha 18-30 mrad)", past),
    ):
        start = time.perf_counter()
        for i in range(loop_count):
            analyse(wheel, contact, OperatingPoint(*(float(p[i]) for p in points)))
        per_single = (time.perf_counter() - start) / loop_count
        for method, solver in (
            ("coupled", "secular"),
            ("coupled", "interpolated"),
            ("approximate", "secular"),
        ):
            runs = []
            for _ in range(3):
                start = time.perf_counter()
                analyse_batch(wheel, contact, *points, method=method, solver=solver)
                runs.append(time.perf_counter() - start)
            per_batch = np.median(runs) / count
            print(
                f"batch of {count} points, {label}, {method}"
                + (f" ({solver})" if method == "coupled" else "")
                + f": {1 / per_batch:,.0f} points/s ({1e6 * per_batch:.1f} us/point)"
                + (
                    f"; loop of single analyse calls (interpolated) {1e6 * per_single:.0f}"
                    f" us/point, ratio {per_single / per_batch:.1f}x"
                    if method == "coupled"
                    else ""
                )
            )


if __name__ == "__main__":
    main()
