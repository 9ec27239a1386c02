"""Benchmark of :mod:`squeal_ros.model.timedomain` (reference configuration, f_z = N).

1. The exact modal integrator against a straightforward ``solve_ivp(method="LSODA",
   max_step=2e-5, rtol=1e-6, atol=1e-10)`` of the same eq. (9) (first-order state (w, w'),
   the same creep law), run side by side. The baseline is slow, so by default it simulates
   ``--baseline-s`` = 0.6 s and its time is scaled to the full duration (printed as such);
   ``--baseline-s 1.5`` runs it in full. Accuracy: peak and rms of v_y over the last 0.1 s of
   each run (both are in the settled limit cycle by then).
2. A batch of 64 operating points (8 angles of attack × 8 speeds over Table 1) against one run.

    PYTHONPATH=. python bench/bench_timedomain.py [--duration 1.5] [--baseline-s 0.6] [--batch 64]

(from the repository root, or with the package installed and without PYTHONPATH).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.integrate import solve_ivp

from squeal_ros.model.contact import ContactGeometry, ContactLaw
from squeal_ros.model.creep import creep_force
from squeal_ros.model.reference import KMH, REFERENCE, TABLE1_RANGES, OperatingPoint
from squeal_ros.model.timedomain import initial_velocities, simulate, simulate_batch
from squeal_ros.wheel_file import load_wheel

SETTLED_SPAN_S = 0.1


def baseline(wheel, contact, point, duration_s):
    """LSODA on (w, w'); returns (wall time s, v_y over the last SETTLED_SPAN_S)."""
    n = wheel.size
    phi_y, _ = wheel.amplitudes(point.lateral_offset_m)
    damping, stiffness = wheel.damping * wheel.omega, wheel.omega**2
    p = point
    t_y = creep_force(p.load_n, p.alpha_rad, p.speed_m_s, p.mu_s, p.gamma_s_per_m, contact)

    def rhs(t, x):
        velocity = x[n:]
        creepage = p.alpha_rad - phi_y @ velocity / p.speed_m_s
        f_y = creep_force(p.load_n, creepage, p.speed_m_s, p.mu_s, p.gamma_s_per_m, contact)
        return np.concatenate(
            [velocity, -damping * velocity - stiffness * x[:n] + phi_y * (f_y - t_y)]
        )

    x0 = np.concatenate([np.zeros(n), initial_velocities(wheel, p, "paper")])
    samples = np.linspace(
        duration_s - SETTLED_SPAN_S, duration_s, int(round(SETTLED_SPAN_S / 1e-5)) + 1
    )
    start = time.perf_counter()
    sol = solve_ivp(
        rhs,
        (0.0, duration_s),
        x0,
        method="LSODA",
        max_step=2e-5,
        rtol=1e-6,
        atol=1e-10,
        t_eval=samples,
    )
    elapsed = time.perf_counter() - start
    if sol.status != 0:
        raise RuntimeError(sol.message)
    return elapsed, phi_y @ sol.y[n:]


def amplitudes(vy):
    return float(np.max(np.abs(vy))), float(np.sqrt(np.mean(vy**2)))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=1.5, help="simulated time (s)")
    parser.add_argument(
        "--baseline-s", type=float, default=0.6, help="simulated time of the LSODA baseline (s)"
    )
    parser.add_argument("--batch", type=int, default=64, help="operating points in the batch")
    args = parser.parse_args(argv)
    wheel, contact = load_wheel("metro_0p85.yaml"), ContactLaw.from_geometry(ContactGeometry())

    start = time.perf_counter()
    single = simulate(wheel, contact, REFERENCE, duration_s=args.duration)
    ours = time.perf_counter() - start
    settled = single.vy_m_s[single.time_s > single.simulated_s - SETTLED_SPAN_S]
    peak, rms = amplitudes(settled)
    print(
        f"exact modal integrator: {args.duration:.2f} s simulated in {ours:.2f} s "
        f"(h = {single.time_step_s * 1e6:.1f} us, "
        f"{single.simulated_s / single.time_step_s:.0f} steps)"
    )
    print(
        f"  limit cycle {single.limit_cycle} after {single.time_to_limit_cycle_s:.2f} s, "
        f"{single.dominant_mode}, f0 = {single.fundamental_hz:.1f} Hz; "
        f"last {SETTLED_SPAN_S} s: peak {peak:.5f} m/s, rms {rms:.5f} m/s"
    )

    lsoda, reference_vy = baseline(wheel, contact, REFERENCE, args.baseline_s)
    scaled = lsoda * args.duration / args.baseline_s
    ref_peak, ref_rms = amplitudes(reference_vy)
    note = (
        ""
        if args.baseline_s == args.duration
        else f" -> {scaled:.2f} s scaled to {args.duration:.2f} s"
    )
    print(f"LSODA baseline: {args.baseline_s:.2f} s simulated in {lsoda:.2f} s{note}")
    print(f"  last {SETTLED_SPAN_S} s: peak {ref_peak:.5f} m/s, rms {ref_rms:.5f} m/s")
    print(
        f"time ratio (ours / baseline at {args.duration:.2f} s): {ours / scaled:.3f}; "
        f"amplitude differences: peak {100 * (peak / ref_peak - 1):+.2f} %, "
        f"rms {100 * (rms / ref_rms - 1):+.2f} %"
    )

    side = int(round(np.sqrt(args.batch)))
    alphas = np.linspace(TABLE1_RANGES["alpha_rad"][0], TABLE1_RANGES["alpha_rad"][2], side)
    speeds = np.linspace(10.0 * KMH, 40.0 * KMH, int(np.ceil(args.batch / side)))
    points = [OperatingPoint(alpha_rad=a, speed_m_s=v) for a in alphas for v in speeds][
        : args.batch
    ]
    start = time.perf_counter()
    batch = simulate_batch(wheel, contact, points, duration_s=args.duration)
    together = time.perf_counter() - start
    squealing = sum(r.limit_cycle for r in batch)
    print(
        f"batch of {len(points)} operating points: "
        f"{together:.2f} s = {together / ours:.2f} x one run "
        f"({squealing} limit cycles; v_y peak {min(r.vy_amplitude_m_s for r in batch):.4f}"
        f"-{max(r.vy_amplitude_m_s for r in batch):.4f} m/s; "
        f"modes {sorted({r.dominant_mode for r in batch if r.limit_cycle})})"
    )


if __name__ == "__main__":
    main()
