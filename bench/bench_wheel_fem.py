#!/usr/bin/env python3
"""Time of ``squeal-ros wheel-modes`` for the shipped generic 0.85 m wheel, every mode to 6 kHz.

On one core (BLAS threads set to 1 before numpy loads): the whole computation (mesh, assembly,
every harmonic until one has no mode below 6 kHz, naming, contact amplitudes at 7 offsets),
median of --runs, at the default 10 mm mesh; then once at half the element size, printing
the largest change of a frequency and of a contact amplitude (of the mode's largest) on
halving. Figures only -- nothing is asserted.  Usage: python3 bench/bench_wheel_fem.py [--runs 3]
"""

from __future__ import annotations

import os

for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[variable] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from squeal_ros.cli import read_profile_csv  # noqa: E402
from squeal_ros.wheel_fem import compute_wheel_modes  # noqa: E402
from squeal_ros.wheel_file import resolve_data_file  # noqa: E402

OFFSETS = [-0.03, -0.02, -0.01, 0.0, 0.01, 0.02, 0.03]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    profile = read_profile_csv(str(resolve_data_file("generic_metro_0p85.csv", "wheels")))
    times = []
    for _ in range(args.runs):
        start = time.perf_counter()
        default = compute_wheel_modes(
            profile, max_frequency_hz=6000, lateral_offsets_m=OFFSETS, mesh_size_m=0.01
        )
        times.append(time.perf_counter() - start)
    print(
        "generic_metro_0p85, modes to 6 kHz, one core: "
        f"{statistics.median(times):.1f} s median of {args.runs} "
        f"({', '.join(f'{t:.1f}' for t in times)}); {default.dof_count} dofs, "
        f"harmonics n = 0..{default.harmonics[-1]}, "
        f"{len(default.modes)} modes, {default.mass_kg:.1f} kg"
    )
    start = time.perf_counter()
    fine = compute_wheel_modes(
        profile, max_frequency_hz=6000, lateral_offsets_m=OFFSETS, mesh_size_m=0.005
    )
    elapsed = time.perf_counter() - start
    coarse = {m.name: m for m in default.modes}
    frequency_change, amplitude_change = 0.0, 0.0
    for mode in fine.modes:
        other = coarse[mode.name]
        frequency_change = max(
            frequency_change, abs(mode.natural_frequency_hz / other.natural_frequency_hz - 1)
        )
        a, b = np.concatenate([other.phi_y, other.phi_z]), np.concatenate([mode.phi_y, mode.phi_z])
        if np.abs(a).max() > 1e-6:  # not torsion
            amplitude_change = max(amplitude_change, np.abs(b - a).max() / np.abs(a).max())
    print(
        f"halved to 5 mm ({fine.dof_count} dofs, {elapsed:.1f} s): "
        f"largest change of a frequency {100 * frequency_change:.3f} %, "
        f"of a contact amplitude {100 * amplitude_change:.3f} % of the mode's largest"
    )


if __name__ == "__main__":
    main()
