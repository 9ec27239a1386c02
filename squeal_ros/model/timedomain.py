"""Nonlinear time-domain simulation of eq. (9) (paper, Sections 3.4 and 4.3–4.5).

    w'' + 2ΞΩ w' + Ω² w = Φ_zᵀ (f_z − N) + Φ_yᵀ (f_y − T_y),
    u_z = Φ_z w,   v_y = Φ_y w',   ξ_y = α − v_y / V_x              (eq. 1–3, 9)

with f_z(u_z) of eq. (4) (zero once contact is lost) and f_y(f_z, ξ_y) of eq. (5)–(7), both
from :mod:`.creep`; ``vertical=False`` imposes f_z = N (the paper's time histories, Section 4.3).

Integrator. Over a step h each mode's oscillator is propagated exactly, its modal force being
linear in time over the step (first-order hold), so lightly damped modes up to any frequency
cost nothing in accuracy. The contact forces at the end of the step are implicit: v_y (and
u_z) at t + h are affine in them, and Newton's method on v_y (on (u_z, v_y) with vertical
dynamics) solves that step equation, with the law's slopes by finite differences. It starts
from the law linearised at the start of the step and stops once the law at the new point
agrees with its linearisation to FORCE_RTOL · N: 1–2 evaluations of the law per step. Like the
trapezoidal rule it is second order and stable in the stiff creep regime (∂f_y/∂v_y ≈ K/V_x
~ 1e6 N s/m, time constants ~10 µs). B runs (operating points, initial conditions) advance
together as (B, n) arrays, so a batch costs little more than one run; a run that has decayed
to the equilibrium is set exactly to it, and the integration stops once all runs are there.

Outputs are analysed in Hann-weighted rms windows of ``WINDOW_S``: the limit cycle is reached
when v_y's rms and every mode's contribution Φ_yi w'_i to it change by less than
``SETTLE_TOLERANCE`` (relative to v_y's rms) from one window to the next, ``SETTLE_WINDOWS``
times in a row up to the end (a quasi-periodic cycle whose window rms keeps beating is not
reported as one). Which mode wins the competition of Section 4.3 depends on the initial
conditions and, near the boundary between two outcomes, on the step. Levels are in dB re
1e-9 m/s. SI units throughout.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields

import numpy as np
from scipy.linalg import expm
from scipy.signal import welch

from .contact import ContactLaw
from .creep import creep_force, normal_force
from .reference import OperatingPoint
from .wheel import ModalBasis

__all__ = [
    "SimulationResult",
    "default_time_step",
    "initial_velocities",
    "modal_propagator",
    "simulate",
    "simulate_batch",
]

LEVEL_REFERENCE_M_S = 1e-9  # velocity level reference (m/s)
WINDOW_S = 0.01  # short-time level window (s)
SETTLE_TOLERANCE = 1e-3  # relative change of the window rms between successive windows
SETTLE_WINDOWS = 5  # successive settled windows needed, up to the end of the run
ANALYSIS_S = 0.5  # longest span analysed at the end of the run (s)
FORCE_RTOL = 1e-4  # Newton stops when the law and its linearisation agree to FORCE_RTOL · N
STEPS_PER_PERIOD = 8  # default step: this many per period of the highest mode, and at most
MAX_TIME_STEP_S = (
    2.5e-5  # this, so that v_y crosses the creep zone (μ N V_x / K ≈ 0.013 m/s) in steps
)
MAX_HISTORY_POINTS = 2**16  # time histories longer than this are decimated
MAX_HARMONICS = 10
EQUILIBRIUM_FLOOR = 1e-12  # modal state norm (m/s kg^1/2) under which a run is at equilibrium
_MAX_NEWTON = 30
_RELATIVE_FD_STEP = 1e-8  # finite-difference steps: creepage, f_z/N and u_z/δ_s


def default_time_step(wheel: ModalBasis) -> float:
    """h = min(1 / (STEPS_PER_PERIOD · f_max), MAX_TIME_STEP_S) in s (accuracy: see the tests)."""
    return min(
        1.0 / (STEPS_PER_PERIOD * float(np.max(wheel.natural_frequency_hz))), MAX_TIME_STEP_S
    )


def modal_propagator(wheel: ModalBasis, time_step_s: float):
    """Exact step of eq. (9)'s modal oscillators under a modal force q_i linear over the step.

    x_i(t+h) = E_i x_i(t) + β0_i q_i(t) + β1_i q_i(t+h) for x_i = (w_i, w'_i). Returns
    ``(E, beta0, beta1)``: E of shape (2n, 2n) acting from the right on row states [w, w'],
    β0 and β1 of shape (2n,) ordered [w part, w' part]. Computed from the matrix exponential
    of the augmented system in the scaled variables (ω_i w_i, w'_i, h q_i) and time t/h.
    """
    h = float(time_step_s)
    omega = wheel.omega
    zeta = wheel.damping / 2.0
    n = wheel.size
    augmented = np.zeros((n, 4, 4))
    augmented[:, 0, 1] = omega * h
    augmented[:, 1, 0] = -omega * h
    augmented[:, 1, 1] = -2.0 * zeta * omega * h
    augmented[:, 1, 2] = 1.0  # the force drives w'
    augmented[:, 2, 3] = 1.0  # the force ramps linearly over the step
    exp = expm(augmented)
    phi, gamma1, gamma2 = exp[:, :2, :2], exp[:, :2, 2], exp[:, :2, 3]
    i = np.arange(n)
    propagator = np.zeros((2 * n, 2 * n))
    propagator[i, i] = phi[:, 0, 0]
    propagator[n + i, i] = phi[:, 0, 1] / omega
    propagator[i, n + i] = phi[:, 1, 0] * omega
    propagator[n + i, n + i] = phi[:, 1, 1]

    def unscale(g):
        return np.concatenate([h * g[:, 0] / omega, h * g[:, 1]])

    return propagator, unscale(gamma1 - gamma2), unscale(gamma2)


def initial_velocities(wheel: ModalBasis, point: OperatingPoint, initial="paper") -> np.ndarray:
    """Generalised modal velocities w'(0) (m/s kg^1/2), shape (n,); displacements start at zero.

    * ``"paper"``: equal modal contributions Φ_yi w'_i summing to v_y(0) = 0.1 V_y (Section 4.3);
    * ``"mode:NAME"``: NAME contributes 0.1 V_y, every other mode 1 % of that (Section 4.5);
    * an array of n values: w'(0) itself.

    Modes with Φ_yi = 0 start at rest under the first two.
    """
    if not isinstance(initial, str):
        velocities = np.array(initial, dtype=float)
        if velocities.shape != (wheel.size,) or not np.all(np.isfinite(velocities)):
            raise ValueError(f"explicit initial modal velocities need {wheel.size} finite values")
        return velocities
    phi_y, _ = wheel.amplitudes(point.lateral_offset_m)
    moving = phi_y != 0
    target = 0.1 * point.sliding_velocity_m_s
    if initial == "paper":
        contribution = np.where(moving, target / max(int(moving.sum()), 1), 0.0)
    elif initial.startswith("mode:"):
        index = wheel.index(initial[len("mode:") :])
        if not moving[index]:
            raise ValueError(f"mode {initial[5:]} has no lateral amplitude at the contact point")
        contribution = np.where(moving, 0.01 * target, 0.0)
        contribution[index] = target
    else:
        raise ValueError(
            f"initial = {initial!r}: expected 'paper', 'mode:NAME' or modal velocities"
        )
    return np.divide(contribution, phi_y, out=np.zeros(wheel.size), where=moving)


@dataclass(frozen=True)
class SimulationResult:
    """One simulated run (SI units; levels in dB re 1e-9 m/s).

    Histories (decimated when longer than MAX_HISTORY_POINTS): ``time_s``, ``vy_m_s``,
    ``force_ratio`` (f_y/N), ``normal_force_ratio`` (f_z/N; 1 without vertical dynamics).
    Windows (WINDOW_S, Hann-weighted rms): ``window_time_s`` (centres), ``level_db`` of v_y
    and ``modal_level_db`` (windows × modes) of each contribution Φ_yi w'_i.
    The figures of the cycle are taken over the analysis span [``analysis_start_s``, end]:
    the settled part (at most ANALYSIS_S) in a limit cycle, else the last ANALYSIS_S.
    ``vy_amplitude_m_s`` is the peak |v_y| there, ``vy_level_db`` the level of its rms;
    ``harmonics`` lists (frequency Hz, PSD level dB re the peak) at multiples of the
    fundamental (the largest spectral peak, interpolated). ``level_slope_db_s`` is the slope
    of v_y's level over the last third of the run: ≈ 0 in a limit cycle, negative in a decay,
    where it is 2Δ = 20 Re λ / ln 10 of the least stable mode (eq. 14 and Section 3.5).
    ``decayed`` runs reached the equilibrium (state below EQUILIBRIUM_FLOOR) and stopped there.
    """

    names: tuple[str, ...]
    operating_point: OperatingPoint
    vertical: bool
    time_step_s: float
    simulated_s: float
    creep_force_n: float  # T_y, eq. (8)
    time_s: np.ndarray
    vy_m_s: np.ndarray
    force_ratio: np.ndarray
    normal_force_ratio: np.ndarray
    window_time_s: np.ndarray
    level_db: np.ndarray
    modal_level_db: np.ndarray
    limit_cycle: bool
    time_to_limit_cycle_s: float | None
    decayed: bool
    level_slope_db_s: float
    analysis_start_s: float
    vy_amplitude_m_s: float
    vy_rms_m_s: float
    vy_level_db: float
    mean_force_ratio: float  # mean f_y / T_y
    modal_rms: dict[str, float]
    dominant_mode: str | None
    dominant_share: float | None  # rms of the dominant mode's contribution / rms of v_y
    fundamental_hz: float | None
    harmonics: tuple[tuple[float, float], ...]
    spectrum_hz: np.ndarray
    spectrum_psd: np.ndarray  # one-sided PSD of v_y (m²/s² per Hz), scipy.signal.welch

    def to_dict(self) -> dict:
        """JSON-ready summary (non-finite numbers become None)."""

        def number(x):
            return float(x) if x is not None and math.isfinite(x) else None

        return {
            "limit_cycle": self.limit_cycle,
            "time_to_limit_cycle_s": number(self.time_to_limit_cycle_s),
            "decayed": self.decayed,
            "level_slope_db_s": number(self.level_slope_db_s),
            "dominant_mode": self.dominant_mode,
            "dominant_share": number(self.dominant_share),
            "fundamental_hz": number(self.fundamental_hz),
            "vy_amplitude_m_s": number(self.vy_amplitude_m_s),
            "vy_rms_m_s": number(self.vy_rms_m_s),
            "vy_level_db": number(self.vy_level_db),
            "mean_force_ratio": number(self.mean_force_ratio),
            "harmonics": [
                {"frequency_hz": number(f), "level_db_re_peak": number(db)}
                for f, db in self.harmonics
            ],
            "modal_rms": {name: number(v) for name, v in self.modal_rms.items()},
            "simulated_s": number(self.simulated_s),
            "time_step_s": number(self.time_step_s),
            "vertical": self.vertical,
        }


def simulate(
    wheel: ModalBasis,
    contact: ContactLaw,
    point: OperatingPoint,
    duration_s: float = 1.5,
    initial="paper",
    vertical: bool = False,
    time_step_s: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimulationResult:
    """Simulate eq. (9) at one operating point from the initial condition ``initial``.

    ``initial``: see :func:`initial_velocities`. ``time_step_s`` defaults to
    :func:`default_time_step`; the duration is rounded up to whole WINDOW_S windows.
    ``progress(fraction)`` is called after every window.
    """
    initial = initial if isinstance(initial, str) else [initial]
    return simulate_batch(
        wheel, contact, [point], duration_s, initial, vertical, time_step_s, progress
    )[0]


def simulate_batch(
    wheel: ModalBasis,
    contact: ContactLaw,
    points: Sequence[OperatingPoint] | Mapping[str, object],
    duration_s: float = 1.5,
    initial="paper",
    vertical: bool = False,
    time_step_s: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> list[SimulationResult]:
    """Simulate B runs in one vectorised integration; same results as B calls of :func:`simulate`.

    ``points``: a sequence of :class:`OperatingPoint`, or a mapping of OperatingPoint field
    names to arrays broadcast together (missing fields take the defaults). ``initial``: one
    specification for every run (a string, or an array of n velocities) or a sequence of B.
    """
    points = _as_points(points)
    count = len(points)
    if isinstance(initial, str) or all(isinstance(x, (int, float, np.number)) for x in initial):
        initial = [initial] * count
    initial = list(initial)
    if len(initial) != count:
        raise ValueError(f"{len(initial)} initial conditions for {count} operating points")
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise ValueError(f"duration_s = {duration_s!r} must be positive and finite")
    h = default_time_step(wheel) if time_step_s is None else float(time_step_s)
    if not (h > 0 and math.isfinite(h)):
        raise ValueError(f"time_step_s = {time_step_s!r} must be positive and finite")
    velocities = np.array([initial_velocities(wheel, p, spec) for p, spec in zip(points, initial)])
    raw = _integrate(wheel, contact, points, velocities, duration_s, h, vertical, progress)
    return [_analyse(raw, b) for b in range(count)]


def _as_points(points) -> list[OperatingPoint]:
    if isinstance(points, Mapping):
        names = [f.name for f in fields(OperatingPoint)]
        unknown = set(points) - set(names)
        if unknown:
            raise ValueError(f"unknown operating point fields {sorted(unknown)}; expected {names}")
        keys = list(points)
        columns = np.broadcast_arrays(
            *(np.atleast_1d(np.asarray(points[k], dtype=float)) for k in keys)
        )
        points = [
            OperatingPoint(**{k: float(c[i]) for k, c in zip(keys, columns)})
            for i in range(columns[0].size)
        ]
    points = list(points)
    if not points:
        raise ValueError("no operating points to simulate")
    for p in points:
        if not (p.speed_m_s > 0 and p.load_n > 0):
            raise ValueError(f"{p}: speed and load must be positive")
        if p.mu_s + p.gamma_s_per_m * p.speed_m_s * abs(p.alpha_rad) <= 0:
            raise ValueError(
                f"{p}: the friction coefficient of eq. (7) is not positive at the equilibrium"
            )
    return points


@dataclass
class _Raw:
    """Per-window and per-step records of a batch integration (internal)."""

    wheel: ModalBasis
    points: list
    vertical: bool
    h: float
    window_steps: int
    windows: int  # windows actually simulated
    creep_force: np.ndarray  # (B,) T_y
    modal_ms: np.ndarray  # (windows, B, n) Hann-weighted mean square of Φ_yi w'_i
    total_ms: np.ndarray  # (windows, B) of v_y
    history_t: np.ndarray  # (H,)
    history_vy: np.ndarray  # (H, B)
    history_f: np.ndarray  # (H, B) f_y
    history_z: np.ndarray | None  # (H, B) f_z, with vertical dynamics only
    tail_vy: np.ndarray  # (tail windows, window steps, B), oldest first
    tail_f: np.ndarray
    decayed: np.ndarray  # (B,) bool


def _integrate(wheel, contact, points, velocities, duration_s, h, vertical, progress) -> _Raw:
    """Integrate eq. (9) for all runs at once, window by window; ``velocities`` (B, n) is w'(0)."""
    n, count = wheel.size, len(points)

    def column(attr):
        return np.array([getattr(p, attr) for p in points], dtype=float)

    alpha, speed, load = column("alpha_rad"), column("speed_m_s"), column("load_n")
    mu_s, gamma = column("mu_s"), column("gamma_s_per_m")
    phi_y, phi_z = (np.array(a) for a in wheel.amplitudes(column("lateral_offset_m")))  # (B, n)
    propagator, beta0, beta1 = modal_propagator(wheel, h)
    lateral0, lateral1 = (
        np.tile(phi_y, 2) * beta0,
        np.tile(phi_y, 2) * beta1,
    )  # state per unit f_y − T_y
    creep_force_n = creep_force(load, alpha, speed, mu_s, gamma, contact)  # T_y, eq. (8)
    inverse_speed = 1.0 / speed
    dv = _RELATIVE_FD_STEP * speed  # a creepage step of _RELATIVE_FD_STEP
    tolerance = FORCE_RTOL * load  # (B,), N

    shifted_alpha = (
        alpha - np.stack([0.0 * dv, dv]) * inverse_speed
    )  # (2, B): creepage at v_y and v_y + dv

    def lateral_law(v):
        """f_y − T_y and ∂/∂v_y at v_y (B,) with f_z = N."""
        f = creep_force(load, shifted_alpha - v * inverse_speed, speed, mu_s, gamma, contact)
        return f[0] - creep_force_n, (f[1] - f[0]) / dv

    window_steps = max(int(round(WINDOW_S / h)), 2)
    windows = max(math.ceil(duration_s / (window_steps * h) - 1e-9), 1)
    steps = windows * window_steps
    decimation = math.ceil(steps / MAX_HISTORY_POINTS)
    tail_windows = min(windows, math.ceil(ANALYSIS_S / (window_steps * h) - 1e-9))
    hann = np.hanning(window_steps + 2)[1:-1]
    hann /= hann.sum()

    modal_ms = np.zeros((windows, count, n))
    total_ms = np.zeros((windows, count))
    history_vy = np.zeros((steps // decimation + 1, count))
    history_f = np.zeros_like(history_vy)
    history_z = np.zeros_like(history_vy) if vertical else None
    tail_vy = np.zeros((tail_windows, window_steps, count))
    tail_f = np.zeros_like(tail_vy)
    decayed = np.zeros(count, dtype=bool)

    state = np.zeros(
        (window_steps + 1, count, 2 * n)
    )  # one window of states [w, w'], row 0 = its start
    force = np.zeros((window_steps + 1, count))  # f_y − T_y at each of those steps
    normal = np.zeros((window_steps + 1, count))  # f_z − N at each of those steps
    state[0, :, n:] = velocities
    v = np.einsum("bi,bi->b", velocities, phi_y)
    a_yy = np.einsum("bi,bi->b", phi_y, lateral1[:, n:])  # ∂v_y(t+h)/∂f_y(t+h)
    if vertical:
        vertical0, vertical1 = np.tile(phi_z, 2) * beta0, np.tile(phi_z, 2) * beta1
        a_zz = np.einsum("bi,bi->b", phi_z, vertical1[:, :n])
        a_zy = np.einsum("bi,bi->b", phi_z, lateral1[:, :n])
        a_yz = np.einsum("bi,bi->b", phi_y, vertical1[:, n:])
        penetration = contact.static_penetration(load)
        du, df = _RELATIVE_FD_STEP * penetration, _RELATIVE_FD_STEP * load
        shifted_u = np.stack([0.0 * du, du])  # (2, B): u_z and u_z + du
        shifted_alpha3 = (
            alpha - np.stack([0.0 * dv, dv, 0.0 * dv]) * inverse_speed
        )  # v_y, v_y + dv, v_y
        shifted_load = np.stack([0.0 * df, 0.0 * df, df])  # f_z, f_z, f_z + df

        def coupled_law(u, v):
            """(f_z − N, ∂/∂u_z, f_y − T_y, ∂/∂u_z, ∂/∂v_y) at u_z, v_y (B,), eq. (4)–(7)."""
            f_z = normal_force(u + shifted_u, load, penetration)
            slope_z = (f_z[1] - f_z[0]) / du
            f = creep_force(
                f_z[0] + shifted_load,
                shifted_alpha3 - v * inverse_speed,
                speed,
                mu_s,
                gamma,
                contact,
            )
            return (
                f_z[0] - load,
                slope_z,
                f[0] - creep_force_n,
                (f[2] - f[0]) / df * slope_z,
                (f[1] - f[0]) / dv,
            )

        u = np.zeros(count)
        contact_state = coupled_law(u, v)
        normal[0], force[0] = contact_state[0], contact_state[2]
    else:
        f_y, slope = lateral_law(v)
        force[0] = f_y

    history_vy[0], history_f[0] = v, force[0] + creep_force_n
    if vertical:
        history_z[0] = normal[0] + load
    history_count = 1
    done = 0
    for window in range(windows):
        if vertical:
            u, v, contact_state = _coupled_window(
                state,
                force,
                normal,
                propagator,
                (lateral0, lateral1, vertical0, vertical1),
                phi_y,
                phi_z,
                (a_yy, a_zz, a_zy, a_yz),
                u,
                v,
                contact_state,
                coupled_law,
                tolerance,
            )
        else:
            v, slope = _lateral_window(
                state,
                force,
                propagator,
                lateral0,
                lateral1,
                phi_y,
                a_yy,
                v,
                slope,
                lateral_law,
                tolerance,
            )
        contributions = state[1:, :, n:] * phi_y  # (L, B, n) Φ_yi w'_i
        vy = contributions.sum(axis=-1)
        modal_ms[window] = np.einsum("l,lbi->bi", hann, contributions**2)
        total_ms[window] = hann @ vy**2
        f_y = force[1:] + creep_force_n
        tail_vy[window % tail_windows], tail_f[window % tail_windows] = vy, f_y
        index = np.arange(window * window_steps + 1, (window + 1) * window_steps + 1)
        keep = index % decimation == 0
        kept = int(keep.sum())
        history_vy[history_count : history_count + kept] = vy[keep]
        history_f[history_count : history_count + kept] = f_y[keep]
        if vertical:
            history_z[history_count : history_count + kept] = normal[1:][keep] + load
        history_count += kept
        done = window + 1
        # at equilibrium: set the state to exactly zero (no denormals);
        # stop when all runs are there
        last = state[-1]
        norm = np.sqrt((last[:, n:] ** 2 + (last[:, :n] * wheel.omega) ** 2).sum(axis=-1))
        rest = norm < EQUILIBRIUM_FLOOR
        if np.any(rest & ~decayed):
            decayed |= rest
            last[decayed] = 0.0
            v = np.where(decayed, 0.0, v)
            if vertical:
                u = np.where(decayed, 0.0, u)
                contact_state = coupled_law(u, v)
                normal[-1], force[-1] = contact_state[0], contact_state[2]
            else:
                force[-1], slope = lateral_law(v)
        state[0], force[0], normal[0] = state[-1], force[-1], normal[-1]
        if progress is not None:
            progress(done / windows)
        if decayed.all():
            break
    order = np.roll(np.arange(tail_windows), -(done % tail_windows))[-min(done, tail_windows) :]
    return _Raw(
        wheel=wheel,
        points=points,
        vertical=vertical,
        h=h,
        window_steps=window_steps,
        windows=done,
        creep_force=np.asarray(creep_force_n),
        modal_ms=modal_ms[:done],
        total_ms=total_ms[:done],
        history_t=np.arange(history_count) * decimation * h,
        history_vy=history_vy[:history_count],
        history_f=history_f[:history_count],
        history_z=history_z[:history_count] if vertical else None,
        tail_vy=tail_vy[order],
        tail_f=tail_f[order],
        decayed=decayed,
    )


def _newton_failed():
    return RuntimeError(
        f"the contact forces did not converge in {_MAX_NEWTON} Newton iterations; "
        "reduce time_step_s"
    )


def _lateral_window(state, force, propagator, load0, load1, phi_y, a_yy, v, slope, law, tolerance):
    """Advance ``state``/``force`` over one window with f_z = N;
    returns v_y and ∂f_y/∂v_y at its end.

    Per step: v_y(t+h) = v_free + a_yy (f_y − T_y)(t+h), solved by Newton from the law at t.
    Runs that have converged keep their values while others iterate, so that a batch gives
    each run's single result.
    """
    n = phi_y.shape[1]
    f = force[0]
    for k in range(len(state) - 1):
        new = state[k + 1]
        np.matmul(state[k], propagator, out=new)
        new += f[:, None] * load0
        v_free = np.einsum("bi,bi->b", new[:, n:], phi_y)
        v_base, f_base, slope_base = v, f, slope
        f_end = f_base  # f_end of a zero step; the first iteration sets it before any read
        pending = None
        for _ in range(_MAX_NEWTON):
            step = (v_free - v_base + a_yy * f_base) / (1.0 - a_yy * slope_base)
            trial = v_base + step
            # the linearised law f_end is consistent with v_y = v_free + a_yy f_end
            trial = (trial, f_base + slope_base * step, *law(trial))
            if pending is not None:
                trial = [np.where(pending, t, old) for t, old in zip(trial, (v, f_end, f, slope))]
            v, f_end, f, slope = trial
            pending = np.abs(f - f_end) > tolerance
            if not pending.any():
                break
            v_base, f_base, slope_base = v, f, slope
        else:
            raise _newton_failed()
        new += f_end[:, None] * load1
        force[k + 1] = f
    return v, slope


def _coupled_window(
    state,
    force,
    normal,
    propagator,
    loads,
    phi_y,
    phi_z,
    gains,
    u,
    v,
    contact_state,
    law,
    tolerance,
):
    """As :func:`_lateral_window` with vertical dynamics: 2-D Newton on (u_z, v_y).

    u_z(t+h) = u_free + a_zz (f_z − N) + a_zy (f_y − T_y),
    v_y(t+h) = v_free + a_yz (f_z − N) + a_yy (f_y − T_y).
    ``contact_state`` is the tuple returned by the law;
    returns (u_z, v_y, contact_state) at the end.
    """
    n = phi_y.shape[1]
    lateral0, lateral1, vertical0, vertical1 = loads
    a_yy, a_zz, a_zy, a_yz = gains
    g, g_u, f, f_u, f_v = contact_state
    for k in range(len(state) - 1):
        new = state[k + 1]
        np.matmul(state[k], propagator, out=new)
        new += f[:, None] * lateral0 + g[:, None] * vertical0
        u_free = np.einsum("bi,bi->b", new[:, :n], phi_z)
        v_free = np.einsum("bi,bi->b", new[:, n:], phi_y)
        u_b, v_b, g_b, g_u_b, f_b, f_u_b, f_v_b = u, v, g, g_u, f, f_u, f_v
        g_end, f_end = g_b, f_b  # of a zero step; the first iteration sets them before any read
        pending = None
        for _ in range(_MAX_NEWTON):
            r_u = u_free - u_b + a_zz * g_b + a_zy * f_b
            r_v = v_free - v_b + a_yz * g_b + a_yy * f_b
            j11, j12 = 1.0 - a_zz * g_u_b - a_zy * f_u_b, -a_zy * f_v_b
            j21, j22 = -(a_yz * g_u_b + a_yy * f_u_b), 1.0 - a_yy * f_v_b
            det = j11 * j22 - j12 * j21
            d_u, d_v = (r_u * j22 - j12 * r_v) / det, (j11 * r_v - j21 * r_u) / det
            trial = u_b + d_u, v_b + d_v
            trial = (*trial, g_b + g_u_b * d_u, f_b + f_u_b * d_u + f_v_b * d_v, *law(*trial))
            if pending is not None:
                trial = [
                    np.where(pending, t, old)
                    for t, old in zip(trial, (u, v, g_end, f_end, g, g_u, f, f_u, f_v))
                ]
            u, v, g_end, f_end, g, g_u, f, f_u, f_v = trial
            pending = (np.abs(f - f_end) > tolerance) | (np.abs(g - g_end) > tolerance)
            if not pending.any():
                break
            u_b, v_b, g_b, g_u_b, f_b, f_u_b, f_v_b = u, v, g, g_u, f, f_u, f_v
        else:
            raise _newton_failed()
        new += f_end[:, None] * lateral1 + g_end[:, None] * vertical1
        force[k + 1], normal[k + 1] = f, g
    return u, v, (g, g_u, f, f_u, f_v)


def _level_db(rms):
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.asarray(rms) / LEVEL_REFERENCE_M_S)


def _refine_peak(freq, level_db, k):
    """Parabolic interpolation of the spectral peak at bin k on the dB scale: (Hz, dB)."""
    if 0 < k < len(level_db) - 1:
        left, centre, right = level_db[k - 1 : k + 2]
        curvature = left - 2.0 * centre + right
        if np.isfinite(curvature) and curvature < 0 and centre >= max(left, right):
            offset = 0.5 * (left - right) / curvature
            return freq[k] + offset * (freq[1] - freq[0]), centre - 0.25 * (left - right) * offset
    return freq[k], level_db[k]


def _spectrum(vy, h):
    """Welch PSD of v_y, its fundamental (largest peak) and harmonics (Hz, dB re the peak)."""
    nperseg = min(len(vy), 2 ** math.ceil(math.log2(0.1 / h)))
    freq, psd = welch(vy, fs=1.0 / h, nperseg=nperseg)
    if not np.any(psd[1:] > 0):
        return freq, psd, None, ()
    with np.errstate(divide="ignore"):
        level = 10.0 * np.log10(psd)
    fundamental, peak = _refine_peak(freq, level, int(np.argmax(psd[1:])) + 1)
    resolution = freq[1] - freq[0]
    harmonics = []
    for order in range(2, MAX_HARMONICS + 2):
        target = order * fundamental
        if target > 0.9 * freq[-1]:
            break
        centre = int(round(target / resolution))
        lo, hi = max(centre - 3, 1), min(centre + 4, len(psd))
        f_h, l_h = _refine_peak(freq, level, lo + int(np.argmax(psd[lo:hi])))
        harmonics.append((float(f_h), float(l_h - peak)))
    return freq, psd, float(fundamental), tuple(harmonics)


def _analyse(raw: _Raw, b: int) -> SimulationResult:
    """Limit-cycle detection and the figures of the cycle for run ``b`` of a batch."""
    wheel, h, steps = raw.wheel, raw.h, raw.window_steps
    window_s = steps * h
    windows = raw.windows
    total = np.sqrt(raw.total_ms[:, b])
    modal = np.sqrt(raw.modal_ms[:, b])
    window_time = np.arange(windows) * window_s + 0.5 * (steps + 1) * h
    with np.errstate(divide="ignore", invalid="ignore"):
        change = np.maximum(
            np.abs(np.diff(total)), np.abs(np.diff(modal, axis=0)).max(axis=1, initial=0.0)
        )
        change = change / total[1:]
    unsettled = np.flatnonzero(~(change <= SETTLE_TOLERANCE))  # NaN (v_y ≡ 0) is unsettled
    first = int(unsettled[-1]) + 1 if unsettled.size else 0  # first window of the settled run
    decayed = bool(raw.decayed[b])
    limit_cycle = not decayed and windows - 1 - first >= SETTLE_WINDOWS
    level = _level_db(total)
    late = np.arange(max(windows - max(windows // 3, 2), 0), windows)  # the last third of the run
    late = late[np.isfinite(level[late])]
    slope = float(np.polyfit(window_time[late], level[late], 1)[0]) if late.size >= 2 else math.nan

    tail = raw.tail_vy.shape[0]
    start = max(first, windows - tail) if limit_cycle else windows - tail
    vy = raw.tail_vy[start - (windows - tail) :, :, b].ravel()
    f_y = raw.tail_f[start - (windows - tail) :, :, b].ravel()
    modal_rms = np.sqrt(raw.modal_ms[start:, b].mean(axis=0))
    rms = float(np.sqrt(np.mean(vy**2)))
    freq, psd, fundamental, harmonics = _spectrum(vy, h)
    dominant = int(np.argmax(modal_rms)) if rms > 0 else None
    with np.errstate(divide="ignore", invalid="ignore"):
        mean_force_ratio = float(np.mean(f_y) / raw.creep_force[b])
    return SimulationResult(
        names=wheel.names,
        operating_point=raw.points[b],
        vertical=raw.vertical,
        time_step_s=h,
        simulated_s=windows * window_s,
        creep_force_n=float(raw.creep_force[b]),
        time_s=raw.history_t,
        vy_m_s=raw.history_vy[:, b],
        force_ratio=raw.history_f[:, b] / raw.points[b].load_n,
        normal_force_ratio=(
            raw.history_z[:, b] / raw.points[b].load_n
            if raw.vertical
            else np.ones_like(raw.history_t)
        ),
        window_time_s=window_time,
        level_db=level,
        modal_level_db=_level_db(modal),
        limit_cycle=limit_cycle,
        time_to_limit_cycle_s=first * window_s if limit_cycle else None,
        decayed=decayed,
        level_slope_db_s=slope,
        analysis_start_s=start * window_s,
        vy_amplitude_m_s=float(np.max(np.abs(vy))),
        vy_rms_m_s=rms,
        vy_level_db=float(_level_db(rms)),
        mean_force_ratio=mean_force_ratio,
        modal_rms=dict(zip(wheel.names, map(float, modal_rms))),
        dominant_mode=None if dominant is None else wheel.names[dominant],
        dominant_share=None if dominant is None else float(modal_rms[dominant] / rms),
        fundamental_hz=fundamental,
        harmonics=harmonics,
        spectrum_hz=freq,
        spectrum_psd=psd,
    )
