"""Benchmark of the squeal monitor (prints figures; no thresholds).

1. One update end to end (sample in -> assessment out, risk included) with the 8-mode
   reference wheel on one core: median and p99 latency of ``Monitor.update`` and
   updates/s, for several numbers of risk samples (default 256), against the goal of
   1 kHz per wheel (p99 <= 1 ms); with the defaults the single-sample assessments that
   reach the model (goal, issue 11: median <= 150 us) and the medians of their parts, side
   by side in the one run: the monitor's own work (the rest), the nominal analysis (the
   analyse_point call), the risk and alpha_c; again with the nominal analyses replayed
   (their results without their cost, nor the caches they evict); the cost of a sample
   that brings no assessment (rate-limited); then ``Monitor.process`` on the same stream.
2. How often the approximate criterion (eq. 14, used for the risk draws) and the coupled
   analysis (eq. 10, the nominal result) disagree on stable / unstable: over a grid of
   operating points (Table 1 x alpha 0-30 mrad), right at the instability onset, as
   onset angles, and as risk curves.

    python bench/bench_monitor.py [--updates 4000] [--cpu 1]
"""

import os

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # one core: no BLAS threads

import argparse  # noqa: E402
import itertools  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from squeal_ros.model.reference import KMH, REFERENCE, TABLE1_RANGES  # noqa: E402
from squeal_ros.model.stability import analyse_batch, analyse_point  # noqa: E402
from squeal_ros.monitor import Monitor, Sample  # noqa: E402
from squeal_ros.monitor import monitor as monitor_module  # noqa: E402
from squeal_ros.parameters import contact_law, defaults  # noqa: E402
from squeal_ros.wheel_file import load_wheel  # noqa: E402


def sample_stream(updates, seed=0):
    """alpha at 1 kHz (5-25 mrad, across alpha_c), speed and load at 100 Hz, all fresh."""
    rng = np.random.default_rng(seed)
    samples = []
    for k in range(updates):
        stamp = 1.0 + 1e-3 * k  # s (a stamp 0 is unset)
        if k % 10 == 0:
            samples.append(Sample(stamp, "speed", REFERENCE.speed_m_s * rng.uniform(0.9, 1.1)))
            samples.append(Sample(stamp, "load", REFERENCE.load_n * rng.uniform(0.9, 1.1)))
        samples.append(Sample(stamp, "alpha", rng.uniform(0.005, 0.025)))
    return samples


class TimedParts(Monitor):
    """A Monitor that records, per single-sample assessment with the model, the time (s) of its
    parts: the nominal analysis (the analyse_point call, to ``nominal``), the risk and alpha_c."""

    def __init__(self, values, wheel, nominal=analyse_point):
        super().__init__(values, wheel)
        self.parts = {"nominal": 0.0, "risk": 0.0, "alpha_c": 0.0}
        self.nominal = nominal

    def _timed(self, part, call, *args, **kwargs):
        start = time.perf_counter()
        result = call(*args, **kwargs)
        self.parts[part] += time.perf_counter() - start
        return result

    def _risk_one(self, point):
        return self._timed("risk", super()._risk_one, point)

    def _alpha_c_one(self, *key):
        return self._timed("alpha_c", super()._alpha_c_one, *key)

    def timed_update(self, sample, reference_s):
        """(time of update (s), the parts' times (s) or None when the model did not run)."""
        self.parts = dict.fromkeys(self.parts, 0.0)
        nominal = monitor_module.analyse_point

        def timed_nominal(*args, **kwargs):
            return self._timed("nominal", self.nominal, *args, **kwargs)

        monitor_module.analyse_point = timed_nominal
        try:
            start = time.perf_counter()
            assessment = self.update(sample, reference_s)
            elapsed = time.perf_counter() - start
        finally:
            monitor_module.analyse_point = nominal
        modelled = assessment is not None and assessment.growth_rate_db_s is not None
        return elapsed, dict(self.parts) if modelled else None


def bench_updates(wheel, updates):
    print(
        f"\n1. Monitor.update, 8-mode wheel, {updates} alpha samples at 1 kHz "
        "(+ speed, load at 100 Hz)"
    )
    samples = sample_stream(updates)
    cases = [
        ({"risk.samples": count}, f"{count:4d} approximate risk samples")
        for count in (0, 64, 256, 1024)
    ]
    cases.append(({"risk.samples": 16, "risk.method": "coupled"}, "  16 coupled risk samples"))
    for values, label in cases:
        monitor = Monitor(values, wheel)
        monitor.precompute()  # as the node does at start-up
        monitor.process(samples[:50])  # warm up
        monitor = Monitor(values, wheel)
        times, risks = [], 0
        for sample in samples:
            start = time.perf_counter()
            assessment = monitor.update(sample)
            times.append(time.perf_counter() - start)
            risks += assessment.risk is not None
        times = np.array(times)
        default = "  (default)" if values == {"risk.samples": 256} else ""
        print(
            f"   {label}: median {1e6 * np.median(times):5.0f} us, "
            f"p99 {1e6 * np.percentile(times, 99):5.0f} us, "
            f"{1 / times.mean():6.0f} updates/s, {risks}/{len(samples)} with a risk{default}"
        )
    print(
        "   defaults, with reference times: the single-sample assessments with the model"
        " (goal: median <= 150 us) and the medians of their parts"
    )
    recorded = []

    def recording(*args, **kwargs):
        recorded.append(analyse_point(*args, **kwargs))
        return recorded[-1]

    def replaying(results):
        return lambda *_, **__: next(results)

    for label, nominal in (
        ("as they run", recording),
        ("the nominal analyses replayed (their results, not their cost)", None),
    ):
        timed = TimedParts({}, wheel, nominal or replaying(iter(list(recorded))))
        totals, parts = [], []
        for sample in samples:
            elapsed, part = timed.timed_update(sample, sample.stamp_s)
            if part is not None:
                totals.append(elapsed)
                parts.append([part["nominal"], part["risk"], part["alpha_c"]])
        totals, parts = np.array(totals), np.array(parts)
        own = totals - parts.sum(axis=1)
        nominal_s, risk_s, alpha_c_s = np.median(parts, axis=0)
        print(
            f"   - {label}: {len(totals)}, median {1e6 * np.median(totals):4.0f} us; monitor"
            f" {1e6 * np.median(own):3.0f} us, nominal coupled analysis {1e6 * nominal_s:4.0f} us,"
            f" 256-draw risk {1e6 * risk_s:3.0f} us, alpha_c {1e6 * alpha_c_s:4.1f} us"
        )
    limited = Monitor({"monitor.max_rate_hz": 1.0}, wheel)
    times = []
    for sample in samples:
        start = time.perf_counter()
        assessment = limited.update(sample, sample.stamp_s)
        if assessment is None:
            times.append(time.perf_counter() - start)
    print(
        "   a sample that brings no assessment (monitor.max_rate_hz 1): "
        f"median {1e6 * np.median(times):4.1f} us,"
        f" p99 {1e6 * np.percentile(times, 99):4.1f} us"
    )
    monitor = Monitor({}, wheel)
    start = time.perf_counter()
    offline = monitor.process(samples)
    elapsed = time.perf_counter() - start
    print(
        f"   Monitor.process, 256 risk samples: {len(offline) / elapsed:.0f} assessments/s "
        "(same results as update)"
    )


def onset_angles(wheel, contact, points, method, iterations=40):
    """Smallest alpha (rad) with an unstable mode, per (speed, load, mu_s, gamma) row, by bisection
    in [0, 40 mrad]."""
    low, high = np.zeros(len(points)), np.full(len(points), 0.04)
    for _ in range(iterations):
        middle = 0.5 * (low + high)
        unstable = analyse_batch(wheel, contact, middle, *points.T, method=method).unstable
        high, low = np.where(unstable, middle, high), np.where(unstable, low, middle)
    return high


def bench_criteria(wheel, contact):
    print(
        "\n2. approximate criterion (eq. 14) against the coupled analysis (eq. 10): "
        "stable or unstable"
    )
    corners = np.array(
        list(
            itertools.product(
                np.array([10.0, 20.0, 30.0, 40.0]) * KMH,
                TABLE1_RANGES["load_n"],
                TABLE1_RANGES["mu_s"],
                (-0.05, -0.1, -0.25, -0.5),
            )
        )
    )
    alphas = np.linspace(0.0, 0.03, 121)
    grid = np.array([(a, *c) for a in alphas for c in corners])
    approximate = analyse_batch(wheel, contact, *grid.T, method="approximate")
    coupled = analyse_batch(wheel, contact, *grid.T, method="coupled")
    differ = approximate.unstable != coupled.unstable
    modes = (approximate.growth_rate_db_s > 0) != (coupled.growth_rate_db_s > 0)
    print(
        "   grid alpha 0-30 mrad (0.25 mrad steps) x V 10-40 km/h x N 25-62.5 kN "
        "x mu_s 0.3-0.5 x gamma -0.05..-0.5:"
        f" {len(grid)} points, {coupled.unstable.mean():.1%} unstable; "
        f"disagree at {differ.sum()} points"
        f" ({differ.mean():.2%}); per mode {dict(zip(wheel.names, modes.sum(axis=0).tolist()))}"
    )
    alpha_c = analyse_batch(wheel, contact, 0.0, *corners.T, method="approximate").alpha_c_rad
    for epsilon in (1e-2, 3e-3, 1e-3, 3e-4, 1e-4):
        near = np.concatenate([alpha_c * (1 + epsilon), alpha_c * (1 - epsilon)])
        rows = np.concatenate([corners, corners])
        a = analyse_batch(wheel, contact, near, *rows.T, method="approximate").unstable
        c = analyse_batch(wheel, contact, near, *rows.T, method="coupled").unstable
        print(
            f"   at alpha_c (1 +- {epsilon:g}): {len(near)} points, disagree at {np.sum(a != c)}"
        )
    onset_a = onset_angles(wheel, contact, corners, "approximate")
    onset_c = onset_angles(wheel, contact, corners, "coupled")
    shift = onset_c - onset_a
    print(
        f"   onset angle (first unstable alpha) over the {len(corners)} corners: "
        "coupled - approximate"
        f" within [{1e9 * shift.min():.1f}, {1e9 * shift.max():.1f}] nrad; onset - alpha_c"
        f" {1e6 * (onset_c - alpha_c).min():.1f} to {1e6 * (onset_c - alpha_c).max():.1f} urad"
    )
    for speed, load in (
        (REFERENCE.speed_m_s, REFERENCE.load_n),
        (40 * KMH, 62.5e3),
        (10 * KMH, 25e3),
    ):
        curve = np.linspace(0.0, 0.03, 301)
        risks = {}
        for method in ("approximate", "coupled"):
            monitor = Monitor({"risk.method": method}, wheel)
            monitor.update(Sample(1.0, "speed", speed))
            monitor.update(Sample(1.0, "load", load))
            risks[method] = np.array([monitor.update(Sample(1.0, "alpha", a)).risk for a in curve])
        gap = np.abs(risks["approximate"] - risks["coupled"])
        print(
            f"   risk curve alpha 0-30 mrad (0.1 mrad), V {speed / KMH:.0f} km/h, "
            f"N {load / 1e3:g} kN, "
            "256 draws:"
            f" max |approximate - coupled| = {gap.max():.4f}, "
            f"differs at {np.count_nonzero(gap)}/{curve.size} angles"
        )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=4000, help="alpha samples per case")
    parser.add_argument(
        "--cpu", type=int, default=None, help="pin to this core (default: the last one)"
    )
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {max(os.sched_getaffinity(0)) if args.cpu is None else args.cpu})
    print(
        f"machine: {platform.machine()}, {platform.python_implementation()} "
        f"{platform.python_version()},"
        f" numpy {np.__version__}, load average {os.getloadavg()[0]:.2f}, one core"
    )
    wheel = load_wheel(defaults()["wheel_file"])
    bench_updates(wheel, args.updates)
    bench_criteria(wheel, contact_law(defaults()))


if __name__ == "__main__":
    main()
