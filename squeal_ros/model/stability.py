"""Linear stability of the wheel modes (paper, Sections 3.5–3.6 and Appendix B).

* :func:`approximate_growth_rates` — eq. (14), each mode alone with the exact c_yy.
* :func:`approximate_critical_damping` — eq. (15).
* :func:`coupled_eigenvalues` — complex eigenvalues of eq. (10) (mode coupling and
  vertical dynamics), each matched to the wheel mode it comes from by participation.
* :func:`batch_eigenvalues` — the same for many operating points at once, using the
  structure of eq. (10): diagonal modal matrices plus rank-1/rank-2 contact terms,
  so that det(s²I + sC + K) = Π Λ_i(s) · S(s) with a 2×2 secular determinant S(s)
  whose 2n roots are found together by the Ehrlich–Aberth iteration.
* :func:`loop_gains` — Appendix B, eq. (B.6)–(B.9).
* :func:`analyse` / :func:`analyse_batch` — everything for operating points.

Growth rates Re(λ) are in 1/s; :func:`growth_rate_db_s` gives Δ = 10 Re(λ)/ln 10 (dB/s).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.optimize import brentq, linear_sum_assignment

from .contact import ContactLaw
from .creep import ContactLinearisation, critical_creepage, linearise
from .reference import OperatingPoint
from .wheel import ModalBasis

__all__ = [
    "BatchStability",
    "METHODS",
    "Stability",
    "analyse",
    "analyse_batch",
    "approximate_critical_damping",
    "approximate_growth_rates",
    "batch_eigenvalues",
    "coupled_eigenvalues",
    "growth_rate_db_s",
    "loop_gain_crossing",
    "loop_gains",
    "state_matrix",
]

METHODS = ("approximate", "coupled")
_DB_PER_NEPER = 10.0 / np.log(10.0)


def growth_rate_db_s(real_part):
    """Δ = 10 Re(λ) / ln 10 in dB/s (Section 3.5)."""
    return _DB_PER_NEPER * np.asarray(real_part)


def approximate_growth_rates(wheel: ModalBasis, c_yy, phi_y):
    """Re(λ_i) ≈ −(η_i ω_i + Φ_yi² c_yy) / 2 (eq. 14), in 1/s; broadcasts c_yy (P,) with Φ_y (P, n)."""
    c_yy = np.asarray(c_yy, dtype=float)[..., None]
    return -0.5 * (wheel.modal_damping + phi_y**2 * c_yy)


def approximate_critical_damping(wheel: ModalBasis, gamma_s_per_m, load_n, phi_y):
    """η_ci = |γ| N Φ_yi² / ω_i (eq. 15): the damping factor under which mode i squeals once saturated."""
    weakening = np.abs(np.asarray(gamma_s_per_m, dtype=float) * np.asarray(load_n, dtype=float))
    return weakening[..., None] * phi_y**2 / wheel.omega


def state_matrix(wheel: ModalBasis, lin: ContactLinearisation, phi_y, phi_z) -> np.ndarray:
    """First-order form of eq. (10) for the state (w, dw/dt): shape (..., 2n, 2n).

    Damping 2ΞΩ + Φ_yᵀ c_yy Φ_y, stiffness Ω² + Φ_zᵀ k_zz Φ_z + Φ_yᵀ k_yz Φ_z; ``lin``
    fields of shape (...) and ``phi_y``/``phi_z`` of shape (..., n) give a stack.
    """
    n = wheel.size
    c_yy, k_zz, k_yz = (np.asarray(v, dtype=float)[..., None, None] for v in (lin.c_yy, lin.k_zz, lin.k_yz))
    phi_y, phi_z = np.asarray(phi_y, dtype=float), np.asarray(phi_z, dtype=float)
    damping = wheel.damping_matrix + c_yy * (phi_y[..., :, None] * phi_y[..., None, :])
    stiffness = wheel.stiffness_matrix + (k_zz * phi_z[..., :, None] + k_yz * phi_y[..., :, None]) * phi_z[..., None, :]
    shape = np.broadcast_shapes(damping.shape, stiffness.shape)[:-2]
    matrix = np.zeros(shape + (2 * n, 2 * n))
    matrix[..., :n, n:] = np.eye(n)
    matrix[..., n:, :n] = -stiffness
    matrix[..., n:, n:] = -damping
    return matrix


def _participation(displacements, roots, omega):
    """Share of each mode in each eigenvector: |w_i|² (ω_i² + |s|²), normalised per root.

    ``displacements`` (..., roots, modes) complex; ``roots`` (..., roots).
    """
    energy = np.abs(displacements) ** 2 * (omega**2 + np.abs(roots)[..., None] ** 2)
    return energy / np.maximum(energy.sum(axis=-1, keepdims=True), np.finfo(float).tiny)


def _assign_owners(share):
    """Mode owning each root: two roots per mode, maximising the total log-participation.

    ``share`` (..., 2n roots, n modes). Where each root's largest share already gives
    every mode two roots that is the optimum; elsewhere the Hungarian algorithm decides.
    """
    owner = np.argmax(share, axis=-1)
    n = share.shape[-1]
    counts = (owner[..., None] == np.arange(n)).sum(axis=-2)
    flat_owner = owner.reshape(-1, share.shape[-2])
    flat_share = share.reshape(-1, share.shape[-2], n)
    for j in np.flatnonzero(~np.all(counts.reshape(-1, n) == 2, axis=1)):
        cost = -np.log(np.maximum(np.repeat(flat_share[j], 2, axis=1), 1e-300))
        rows, cols = linear_sum_assignment(cost)
        flat_owner[j, rows] = cols // 2
    return flat_owner.reshape(owner.shape)


def _per_mode(roots, owner):
    """Least stable root and largest |Im| per mode, from 2n roots of which each mode owns two.

    ``roots`` and ``owner`` (mode index per root) have shape (..., 2n); returns two
    arrays of shape (..., n).
    """
    order = np.argsort(owner, axis=-1, kind="stable")
    pairs = np.take_along_axis(roots, order, axis=-1).reshape(roots.shape[:-1] + (-1, 2))
    return pairs.real.max(axis=-1), np.abs(pairs.imag).max(axis=-1)


def coupled_eigenvalues(wheel: ModalBasis, lin: ContactLinearisation, phi_y, phi_z):
    """Eigenvalues of eq. (10) by dense eig, matched to wheel modes by participation.

    Each mode owns two of the 2n eigenvalues (a conjugate pair, or two real ones when
    overdamped); the matching is the assignment of largest total log-participation,
    so it does not depend on frequency order. Works on one point or on a stack (the
    shapes of :func:`state_matrix`). Returns (growth 1/s, damped circular frequency
    rad/s), each of shape (..., n).
    """
    n = wheel.size
    roots, vectors = np.linalg.eig(state_matrix(wheel, lin, phi_y, phi_z))
    displacements = np.swapaxes(vectors[..., :n, :], -1, -2)  # (..., 2n roots, n modes)
    return _per_mode(roots, _assign_owners(_participation(displacements, roots, wheel.omega)))


def _secular_sums(s, d, w2, u, z):
    """Sums a_xy = Σ x_i y_i / Λ_i(s) and b_xy = d a_xy / ds over the modes, Λ_i = s² + d_i s + ω_i².

    Shapes: s (P, R); d, w2, u, z (P, n). Returns 1/Λ (P, R, n), Σ Λ_i'/Λ_i (P, R) and
    the sums (a_uu, a_uz, a_zz, b_uu, b_uz, b_zz), each (P, R) — 0 where Φ_z = 0.
    """
    sc = s[..., None]
    inv = 1.0 / ((sc + d[:, None, :]) * sc + w2[:, None, :])
    log_lambda = (2.0 * sc + d[:, None, :]) * inv  # Λ'/Λ
    dinv = -log_lambda * inv

    def sums(weights):
        weights = weights[:, None, :]
        return (inv * weights).sum(axis=-1), (dinv * weights).sum(axis=-1)

    a_uu, b_uu = sums(u * u)
    if np.any(z):
        (a_uz, b_uz), (a_zz, b_zz) = sums(u * z), sums(z * z)
    else:  # no vertical dynamics: S = 1 + s c a_uu (rank one)
        a_uz = b_uz = a_zz = b_zz = 0.0
    return inv, log_lambda.sum(axis=-1), (a_uu, a_uz, a_zz, b_uu, b_uz, b_zz)


def _secular_log_derivative(s, d, w2, u, z, c, kzz, kyz):
    """P'(s)/P(s) for P(s) = det(s²I + sC + K) = Π Λ_i(s) · S(s), eq. (10).

    S = det(I + Wᵀ Λ⁻¹ U) = 1 + k_zz a_zz + k_yz a_uz + s c a_uu + s c k_zz (a_uu a_zz − a_uz²)
    with U = [Φ_yᵀ Φ_zᵀ], W = [s c Φ_yᵀ + k_yz Φ_zᵀ, k_zz Φ_zᵀ]. c, kzz, kyz have shape (P,).
    """
    _, log_lambda, (a_uu, a_uz, a_zz, b_uu, b_uz, b_zz) = _secular_sums(s, d, w2, u, z)
    c, kzz, kyz = c[:, None], kzz[:, None], kyz[:, None]
    det2 = a_uu * a_zz - a_uz * a_uz
    ddet2 = b_uu * a_zz + a_uu * b_zz - 2.0 * a_uz * b_uz
    sc = s * c
    secular = 1.0 + kzz * a_zz + kyz * a_uz + sc * (a_uu + kzz * det2)
    dsecular = kzz * b_zz + kyz * b_uz + c * (a_uu + kzz * det2) + sc * (b_uu + kzz * ddet2)
    with np.errstate(divide="ignore", invalid="ignore"):
        return log_lambda + dsecular / secular


def _eigenvectors(s, d, w2, u, z, c, kzz, kyz):
    """Modal displacements w (P, R, n) of the roots s of eq. (10), from the null vector of T.

    T = I + Wᵀ Λ⁻¹ U is singular at a root; with its null vector y, w = Λ⁻¹ (Φ_yᵀ y₁ + Φ_zᵀ y₂).
    """
    inv, _, (a_uu, a_uz, a_zz, _b_uu, _b_uz, _b_zz) = _secular_sums(s, d, w2, u, z)
    c, kzz, kyz = c[:, None], kzz[:, None], kyz[:, None]
    t11, t12 = 1.0 + s * c * a_uu + kyz * a_uz, s * c * a_uz + kyz * a_zz
    t21, t22 = kzz * a_uz + 0.0 * s, 1.0 + kzz * a_zz + 0.0 * s
    use_first = np.abs(t12) + np.abs(t11) >= np.abs(t22) + np.abs(t21)
    y1 = np.where(use_first, -t12, t22)
    y2 = np.where(use_first, t11, -t21)
    return inv * (u[:, None, :] * y1[..., None] + z[:, None, :] * y2[..., None])


def _aberth(roots, d, w2, u, z, c, kzz, kyz, max_iterations, tol):
    """Ehrlich–Aberth iteration on the secular form of eq. (10) for P points at once.

    ``roots`` (P, n) are starting values in the upper half-plane; as the polynomial is
    real, each root also repels the conjugates of all of them. Returns all 2n roots
    (P, 2n) and which points converged (all steps below ``tol`` relative, roots still
    in the upper half-plane, and Vieta's sum of the roots, −trace(C), respected).
    """
    roots = roots.copy()
    count = roots.shape[1]
    diagonal = np.arange(count)
    active = np.arange(roots.shape[0])
    converged = np.zeros(roots.shape[0], dtype=bool)
    for _ in range(max_iterations):
        s = roots[active]
        log_derivative = _secular_log_derivative(
            s, d[active], w2[active], u[active], z[active], c[active], kzz[active], kyz[active]
        )
        with np.errstate(divide="ignore"):
            newton = 1.0 / log_derivative
        gaps = s[:, :, None] - s[:, None, :]
        gaps[:, diagonal, diagonal] = 1.0
        repulsion = (1.0 / gaps).sum(axis=-1) - 1.0 + (1.0 / (s[:, :, None] - s[:, None, :].conj())).sum(axis=-1)
        with np.errstate(invalid="ignore"):
            step = newton / (1.0 - newton * repulsion)
        # a root hit exactly makes 0·∞ = NaN: it needs no further step
        step = np.where(np.isfinite(step), step, 0.0)
        roots[active] = s - step
        done = np.all(np.abs(step) <= tol * np.maximum(np.abs(s), 1.0), axis=1)
        converged[active[done]] = True
        active = active[~done]
        if active.size == 0:
            break
    converged &= np.all(roots.imag > 0, axis=1)
    roots = np.concatenate([roots, roots.conj()], axis=1)
    trace = -(d + c[:, None] * u**2).sum(axis=1)
    converged &= np.abs(roots.sum(axis=1) - trace) <= 1e-8 * np.abs(roots).sum(axis=1)
    return roots, converged


_BLOCK = 256  # points per block: keeps the (points, n, n) complex temporaries in cache


def batch_eigenvalues(wheel: ModalBasis, lin: ContactLinearisation, phi_y, phi_z, max_iterations=30, tol=1e-11):
    """Eigenvalues of eq. (10) for P operating points at once.

    ``lin`` holds arrays of shape (P,), ``phi_y``/``phi_z`` shape (P, n). Where the
    contact damping is weak against the lowest mode (|c_yy| Σ Φ_y² < min ω — the slip
    regime past α_c, where squeal is decided), det(s²I + sC + K) = Π Λ_i(s) · S(s) with
    the 2×2 secular determinant S, and its roots are found together by the
    Ehrlich–Aberth iteration started from each mode's own roots: O(n²) per point.
    Elsewhere (the creep regime, where the contact pins the wheel) and where that does
    not converge, stacked dense eig. Roots are attributed to modes by participation,
    exactly as in :func:`coupled_eigenvalues`. Returns (growth 1/s, damped ω rad/s),
    each of shape (P, n).
    """
    n = wheel.size
    c = np.atleast_1d(np.asarray(lin.c_yy, dtype=float))
    kzz = np.broadcast_to(np.asarray(lin.k_zz, dtype=float), c.shape)
    kyz = np.broadcast_to(np.asarray(lin.k_yz, dtype=float), c.shape)
    u = np.broadcast_to(phi_y, c.shape + (n,))
    z = np.broadcast_to(phi_z, c.shape + (n,))
    growth = np.empty(c.shape + (n,))
    omega_d = np.empty(c.shape + (n,))
    for start in range(0, c.shape[0], _BLOCK):
        block = slice(start, start + _BLOCK)
        growth[block], omega_d[block] = _block_eigenvalues(
            wheel, c[block], kzz[block], kyz[block], u[block], z[block], max_iterations, tol
        )
    return growth, omega_d


def _block_eigenvalues(wheel, c, kzz, kyz, u, z, max_iterations, tol):
    """:func:`batch_eigenvalues` for one block of points (arrays (P,) and (P, n))."""
    n = wheel.size
    points = c.shape[0]
    d = np.broadcast_to(wheel.modal_damping, (points, n))
    w2 = np.broadcast_to(wheel.omega**2, (points, n))
    growth = np.empty((points, n))
    omega_d = np.empty((points, n))
    # each mode alone: s² + (d_i + c u_i²) s + (ω_i² + k_zz z_i² + k_yz u_i z_i) = 0
    b = d + c[:, None] * u**2
    q = w2 + kzz[:, None] * z**2 + kyz[:, None] * u * z
    disc = np.sqrt((b * b - 4.0 * q).astype(complex))
    weak = ((c <= 0) | (c * (u * u).sum(axis=1) < wheel.omega.min())) & np.all(disc.imag > 0, axis=1)
    secular = np.flatnonzero(weak)
    solved = np.zeros(points, dtype=bool)
    if secular.size:
        args = (a[secular] for a in (d, w2, u, z, c, kzz, kyz))
        roots, ok = _aberth((-b[secular] + disc[secular]) / 2.0, *args, max_iterations, tol)
        idx, roots = secular[ok], roots[ok]
        vectors = _eigenvectors(roots, d[idx], w2[idx], u[idx], z[idx], c[idx], kzz[idx], kyz[idx])
        owner = _assign_owners(_participation(vectors, roots, wheel.omega))
        growth[idx], omega_d[idx] = _per_mode(roots, owner)
        solved[idx] = True
    dense = np.flatnonzero(~solved)
    if dense.size:
        stack = ContactLinearisation(kzz[dense], c[dense], kyz[dense], np.nan)
        growth[dense], omega_d[dense] = coupled_eigenvalues(wheel, stack, u[dense], z[dense])
    return growth, omega_d


def loop_gains(wheel: ModalBasis, lin: ContactLinearisation, phi_y, phi_z, omega):
    """Loop gains (H, H1, H2) of the lateral contact force over circular frequencies ω (Appendix B).

    Mobilities (B.9): [[H_yy, H_yz], [H_yz, H_zz]] = jω Φ (−ω² + 2jωΞΩ + Ω²)⁻¹ Φᵀ;
    H1 = (k_yz/k_zz) (−H_yz / (H_zz + jω/k_zz)) (B.7);
    H2 = c_yy (H_yz² / (H_zz + jω/k_zz) − H_yy) (B.8); H = H1 + H2 (B.6).
    Without vertical contact (Φ_z = 0 or k_zz = 0) H1 = 0 and H2 = −c_yy H_yy.
    """
    omega = np.asarray(omega, dtype=float)
    jw = 1j * omega[..., None]
    receptance = 1.0 / (-(omega[..., None] ** 2) + jw * wheel.modal_damping + wheel.omega**2)
    h_yy = 1j * omega * (receptance * phi_y**2).sum(-1)
    h_yz = 1j * omega * (receptance * phi_y * phi_z).sum(-1)
    h_zz = 1j * omega * (receptance * phi_z**2).sum(-1)
    k_zz, k_yz, c_yy = float(lin.k_zz), float(lin.k_yz), float(lin.c_yy)
    if np.any(phi_z != 0) and k_zz > 0:
        vertical = h_zz + 1j * omega / k_zz
        h1 = (k_yz / k_zz) * (-h_yz / vertical)
        h2 = c_yy * (h_yz**2 / vertical - h_yy)
    else:
        h1 = np.zeros_like(h_yy)
        h2 = -c_yy * h_yy
    return h1 + h2, h1, h2


def loop_gain_crossing(wheel: ModalBasis, lin: ContactLinearisation, phi_y, phi_z, mode: int, points=4001):
    """Circular frequency ω' (rad/s) near mode ``mode`` where Im H = 0 (Appendix B.3), or None.

    Searched between the geometric means of ω_mode and its neighbouring natural
    frequencies; where Im H changes sign more than once there, the crossing with the
    largest Re H is returned (the one that decides stability by the Nyquist criterion).
    """
    ordered = np.sort(wheel.omega)
    centre = wheel.omega[mode]
    position = int(np.searchsorted(ordered, centre))
    low = np.sqrt(ordered[position - 1] * centre) if position > 0 else 0.5 * centre
    high = np.sqrt(ordered[position + 1] * centre) if position + 1 < ordered.size else 1.5 * centre
    grid = np.linspace(low, high, points)

    def imaginary(w):
        return loop_gains(wheel, lin, phi_y, phi_z, w)[0].imag

    values = imaginary(grid)
    changes = np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)
    best, best_real = None, -np.inf
    for k in changes:
        root = brentq(imaginary, grid[k], grid[k + 1], xtol=1e-9)
        real = float(loop_gains(wheel, lin, phi_y, phi_z, root)[0].real)
        if real > best_real:
            best, best_real = float(root), real
    return best


@dataclass(frozen=True)
class Stability:
    """Stability of every wheel mode at one operating point (SI; growth in dB/s)."""

    operating_point: OperatingPoint
    method: str
    names: tuple[str, ...]
    alpha_c_rad: float | None
    linearisation: ContactLinearisation
    natural_frequency_hz: np.ndarray
    frequency_hz: np.ndarray  # damped frequency |Im λ|/2π (natural frequency for "approximate")
    damping: np.ndarray  # effective damping factor −2 Re λ / |λ| (η_i − η_ci for "approximate")
    critical_damping: np.ndarray  # η_ci = max(−c_yy, 0) Φ_yi² / ω_i (eq. 15 with the exact c_yy)
    growth_rate_db_s: np.ndarray

    @property
    def unstable(self) -> np.ndarray:
        return self.growth_rate_db_s > 0

    @property
    def is_unstable(self) -> bool:
        return bool(np.any(self.unstable))

    @property
    def predicted_index(self) -> int | None:
        """Index of the mode with the largest growth rate among unstable ones; None when stable."""
        return int(np.argmax(self.growth_rate_db_s)) if self.is_unstable else None

    @property
    def predicted_mode(self) -> str | None:
        index = self.predicted_index
        return None if index is None else self.names[index]

    @property
    def predicted_frequency_hz(self) -> float | None:
        index = self.predicted_index
        return None if index is None else float(self.frequency_hz[index])

    @property
    def max_growth_rate_db_s(self) -> float:
        return float(np.max(self.growth_rate_db_s))


@dataclass(frozen=True)
class BatchStability:
    """Stability at P operating points: per-mode arrays of shape (P, n), per-point arrays (P,)."""

    names: tuple[str, ...]
    c_yy: np.ndarray
    frequency_hz: np.ndarray
    growth_rate_db_s: np.ndarray
    speed_m_s: np.ndarray
    load_n: np.ndarray
    mu_s: np.ndarray
    gamma_s_per_m: np.ndarray
    contact: ContactLaw

    @cached_property
    def alpha_c_rad(self) -> np.ndarray:
        """(P,) critical creepage, NaN where there is none (computed when first asked for)."""
        return np.atleast_1d(critical_creepage(self.speed_m_s, self.load_n, self.mu_s, self.gamma_s_per_m, self.contact))

    @property
    def unstable(self) -> np.ndarray:
        """(P,) True where at least one mode is unstable."""
        return np.any(self.growth_rate_db_s > 0, axis=1)

    @property
    def max_growth_rate_db_s(self) -> np.ndarray:
        return self.growth_rate_db_s.max(axis=1)

    @property
    def predicted_index(self) -> np.ndarray:
        """(P,) index of the fastest-growing mode, −1 where stable."""
        return np.where(self.unstable, np.argmax(self.growth_rate_db_s, axis=1), -1)


def _check_method(method: str):
    if method not in METHODS:
        raise ValueError(f"method {method!r} must be one of {', '.join(METHODS)}")


SOLVERS = ("secular", "dense")


def _growth_and_frequency(wheel, lin, phi_y, phi_z, method, solver="dense"):
    if method == "approximate":
        growth = approximate_growth_rates(wheel, lin.c_yy, phi_y)
        return growth, np.broadcast_to(wheel.omega, growth.shape)
    return (batch_eigenvalues if solver == "secular" else coupled_eigenvalues)(wheel, lin, phi_y, phi_z)


def analyse(wheel: ModalBasis, contact: ContactLaw, point: OperatingPoint, method: str = "coupled") -> Stability:
    """Stability of every mode at one operating point: eq. (14)–(15) or eq. (10)."""
    _check_method(method)
    p = point
    lin = linearise(p.alpha_rad, p.speed_m_s, p.load_n, p.mu_s, p.gamma_s_per_m, contact)
    phi_y, phi_z = wheel.amplitudes(p.lateral_offset_m)
    growth, omega_d = _growth_and_frequency(wheel, lin, phi_y, phi_z, method)
    alpha_c = critical_creepage(p.speed_m_s, p.load_n, p.mu_s, p.gamma_s_per_m, contact)
    if method == "approximate":
        damping = -2.0 * growth / wheel.omega
    else:
        damping = -2.0 * growth / np.hypot(growth, omega_d)
    return Stability(
        operating_point=p,
        method=method,
        names=wheel.names,
        alpha_c_rad=None if np.isnan(alpha_c) else alpha_c,
        linearisation=lin,
        natural_frequency_hz=wheel.natural_frequency_hz,
        frequency_hz=omega_d / (2.0 * np.pi),
        damping=damping,
        critical_damping=np.maximum(-float(lin.c_yy), 0.0) * phi_y**2 / wheel.omega,
        growth_rate_db_s=growth_rate_db_s(growth),
    )


def analyse_batch(
    wheel: ModalBasis,
    contact: ContactLaw,
    alpha_rad,
    speed_m_s,
    load_n,
    mu_s,
    gamma_s_per_m,
    lateral_offset_m=0.0,
    method: str = "coupled",
    solver: str = "secular",
) -> BatchStability:
    """Vectorised :func:`analyse` over P operating points given as broadcastable arrays (SI).

    ``solver`` for the coupled method: "secular" (:func:`batch_eigenvalues`, fastest for
    many points) or "dense" (stacked eig as in :func:`analyse`: the same numbers as
    :func:`analyse` point by point, and the cheaper for one or a few points).
    """
    _check_method(method)
    if solver not in SOLVERS:
        raise ValueError(f"solver {solver!r} must be one of {', '.join(SOLVERS)}")
    alpha, speed, load, mu, gamma, offset = (
        np.atleast_1d(a).astype(float)
        for a in np.broadcast_arrays(alpha_rad, speed_m_s, load_n, mu_s, gamma_s_per_m, lateral_offset_m)
    )
    lin = linearise(alpha, speed, load, mu, gamma, contact)
    phi_y, phi_z = wheel.amplitudes(offset)
    growth, omega_d = _growth_and_frequency(wheel, lin, phi_y, phi_z, method, solver)
    return BatchStability(
        names=wheel.names,
        c_yy=lin.c_yy,
        frequency_hz=omega_d / (2.0 * np.pi),
        growth_rate_db_s=growth_rate_db_s(growth),
        speed_m_s=speed,
        load_n=load,
        mu_s=mu,
        gamma_s_per_m=gamma,
        contact=contact,
    )
