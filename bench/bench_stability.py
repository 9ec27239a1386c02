"""Benchmark of the linear stability analysis (prints figures; no thresholds).

Single operating point, coupled analysis (eq. 10), for the 8-mode reference wheel and a
40-mode synthetic wheel: median and p99 latency of `analyse`. Batch: 10^4 random points
(half below, half above alpha_c) through `analyse_batch` against a loop of `analyse`
calls over the same points, side by side in one run.

    python bench/bench_stability.py
"""
import platform
import time

import numpy as np

from squeal_ros.model.contact import ContactGeometry, ContactLaw
from squeal_ros.model.reference import REFERENCE, OperatingPoint
from squeal_ros.model.stability import analyse, analyse_batch
from squeal_ros.model.wheel import ModalBasis
from squeal_ros.wheel_file import load_wheel


def synthetic_wheel(count, seed=3):
    rng = np.random.default_rng(seed)
    frequencies = np.sort(rng.uniform(200, 6000, count))
    return ModalBasis(
        tuple(f"M{i}" for i in range(count)), frequencies, np.full(count, 1e-4), [0.0],
        [rng.uniform(0.02, 0.12, count)], [rng.uniform(-0.03, 0.03, count)],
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
    return (rng.uniform(0.0, 0.03, count), rng.uniform(2.0, 12.0, count), rng.uniform(25e3, 62.5e3, count),
            rng.uniform(0.3, 0.5, count), rng.uniform(-0.5, -0.05, count))


def main():
    print(f"machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}, numpy {np.__version__}")
    contact = ContactLaw.from_geometry(ContactGeometry())
    wheels = {"8-mode reference": load_wheel("metro_0p85.yaml"), "40-mode synthetic": synthetic_wheel(40)}
    for label, wheel in wheels.items():
        for method in ("coupled", "approximate"):
            analyse(wheel, contact, REFERENCE, method)
            median, p99 = latency(lambda: analyse(wheel, contact, REFERENCE, method), 3000)
            print(f"single point, {label}, {method}: median {1e6 * median:.0f} us, p99 {1e6 * p99:.0f} us")
    wheel = wheels["8-mode reference"]
    count, loop_count = 10_000, 2_000
    mixed = random_points(count)
    past = (np.random.default_rng(1).uniform(0.018, 0.03, count),) + random_points(count, seed=2)[1:]
    for label, points in (("mixed (alpha 0-30 mrad)", mixed), ("past alpha_c (alpha 18-30 mrad)", past)):
        start = time.perf_counter()
        for i in range(loop_count):
            analyse(wheel, contact, OperatingPoint(*(float(p[i]) for p in points)))
        per_single = (time.perf_counter() - start) / loop_count
        for method in ("coupled", "approximate"):
            runs = []
            for _ in range(3):
                start = time.perf_counter()
                analyse_batch(wheel, contact, *points, method=method)
                runs.append(time.perf_counter() - start)
            per_batch = np.median(runs) / count
            print(f"batch of {count} points, {label}, {method}: {1 / per_batch:,.0f} points/s ({1e6 * per_batch:.1f} us/point)"
                  + (f"; loop of single coupled calls {1e6 * per_single:.0f} us/point, ratio {per_single / per_batch:.1f}x" if method == "coupled" else ""))


if __name__ == "__main__":
    main()
