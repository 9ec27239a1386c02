"""Linear stability of the wheel modes (paper, Sections 3.5–3.6 and Appendix B).

* :func:`approximate_growth_rates`, :func:`approximate_critical_damping` — eq. (14), (15):
  each mode alone with the exact c_yy.
* :func:`coupled_eigenvalues` — the complex eigenvalues of eq. (10) by dense eig, each
  attributed to the wheel mode it comes from by participation, not by frequency order.
* :func:`batch_eigenvalues` — the same for many points: with Φ_z = 0,
  det(s²I + sC + K) = Π Λ_i(s) · (1 + s c_yy Σ Φ_yi²/Λ_i(s)) depends on c_yy alone, so its
  roots are tabulated against c_yy per wheel and each point takes a Newton step from
  them; other points take stacked dense eig. A point's result never depends on its batch.
* :func:`loop_gains`, :func:`loop_gain_crossing` — Appendix B, eq. (B.6)–(B.9).
* :func:`analyse` / :func:`analyse_batch` — everything for operating points.

Growth rates Re(λ) are in 1/s; :func:`growth_rate_db_s` gives Δ = 10 Re(λ)/ln 10 (dB/s).
"""

from __future__ import annotations

import bisect
import math
import threading
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .contact import ContactLaw
from .creep import ContactLinearisation, critical_creepage, lateral_damping, linearise
from .reference import OperatingPoint
from .wheel import ModalBasis

__all__ = [
    "BatchStability",
    "METHODS",
    "SOLVERS",
    "Stability",
    "analyse",
    "analyse_batch",
    "analyse_point",
    "approximate_critical_damping",
    "approximate_growth_rates",
    "batch_eigenvalues",
    "coupled_eigenvalues",
    "growth_rate_db_s",
    "loop_gain_crossing",
    "loop_gains",
    "tabulate",
    "state_matrix",
]

METHODS = ("approximate", "coupled")
_DB_PER_NEPER = 10.0 / np.log(10.0)
_TINY = np.finfo(float).tiny
_FLOAT = np.dtype(float)


def growth_rate_db_s(real_part):
    """Δ = 10 Re(λ) / ln 10 in dB/s (Section 3.5)."""
    return _DB_PER_NEPER * np.asarray(real_part)


def approximate_growth_rates(wheel: ModalBasis, c_yy, phi_y):
    """Re(λ_i) ≈ −(η_i ω_i + Φ_yi² c_yy) / 2 (eq. 14), in 1/s;
    broadcasts c_yy (P,) with Φ_y (P, n)."""
    c_yy = np.asarray(c_yy, dtype=float)[..., None]
    return -0.5 * (wheel.modal_damping + phi_y**2 * c_yy)


def approximate_critical_damping(wheel: ModalBasis, gamma_s_per_m, load_n, phi_y):
    """η_ci = |γ| N Φ_yi² / ω_i (eq. 15):
    the damping factor under which mode i squeals once saturated."""
    weakening = np.abs(np.asarray(gamma_s_per_m, dtype=float) * np.asarray(load_n, dtype=float))
    return weakening[..., None] * phi_y**2 / wheel.omega


def state_matrix(wheel: ModalBasis, lin: ContactLinearisation, phi_y, phi_z) -> np.ndarray:
    """First-order form of eq. (10) for the state (w, dw/dt): shape (..., 2n, 2n).

    Damping 2ΞΩ + Φ_yᵀ c_yy Φ_y, stiffness Ω² + Φ_zᵀ k_zz Φ_z + Φ_yᵀ k_yz Φ_z; ``lin``
    fields of shape (...) and ``phi_y``/``phi_z`` of shape (..., n) give a stack.
    """
    n = wheel.size
    c_yy, k_zz, k_yz = (
        np.asarray(v, dtype=float)[..., None, None] for v in (lin.c_yy, lin.k_zz, lin.k_yz)
    )
    phi_y, phi_z = np.asarray(phi_y, dtype=float), np.asarray(phi_z, dtype=float)
    damping = c_yy * (phi_y[..., :, None] * phi_y[..., None, :])
    stiffness = (k_zz * phi_z[..., :, None] + k_yz * phi_y[..., :, None]) * phi_z[..., None, :]
    matrix = np.empty(np.broadcast(damping, stiffness).shape[:-2] + (2 * n, 2 * n))
    matrix[...] = wheel.free_state_matrix
    matrix[..., n:, n:] -= damping
    matrix[..., n:, :n] -= stiffness
    return matrix


def _fold_sum(x):
    """Σ over the first axis in a fixed pairwise order, by elementwise adds.

    Each element of the result is the same function of its own column whatever the
    array's other columns, shape or memory layout (``x.sum(axis)`` may change its
    summation order with those), so a batch gives the single-point results bit for bit.
    """
    size = len(x)
    while size > 1:
        half = size // 2
        head = x[:half] + x[half : 2 * half]
        if size % 2:
            head[-1] += x[-1]
        x, size = head, half
    return x[0]


def _shares(energy):
    """Participation shares from energies with the modes on the first axis: (n, ...) → (..., n)."""
    shares = energy / np.maximum(_fold_sum(energy), _TINY)
    return shares.transpose(tuple(range(1, shares.ndim)) + (0,))


def _assignments(costs) -> np.ndarray:
    """Least-cost perfect matchings of B square cost matrices (B, n, n): the column of each
    row (B, n), by ``scipy.optimize.linear_sum_assignment`` per matrix (imported on use:
    scipy.optimize takes 0.3 s to import, and most batches have no ambiguous point)."""
    from scipy.optimize import linear_sum_assignment

    costs = np.asarray(costs, dtype=float)
    columns = np.empty(costs.shape[:2], dtype=np.intp)
    for matrix, row in zip(costs, columns):
        row[:] = linear_sum_assignment(matrix)[1]
    return columns


def _modal_shares(modal, roots, omega):
    """Share of each mode in each eigenvector: |w_i|² (ω_i² + |s|²), normalised per root.

    ``modal`` (n modes, ..., roots) complex displacements, ``roots`` (..., roots); returns
    (..., roots, n)."""
    stiffness = (omega**2).reshape((-1,) + (1,) * roots.ndim)
    return _shares((modal.real**2 + modal.imag**2) * (stiffness + (roots.real**2 + roots.imag**2)))


def _assign_owners(share):
    """Mode owning each root: two roots per mode, maximising the total log-participation.

    ``share`` (..., 2n roots, n modes). Where each root's largest share already gives
    every mode two roots that is the optimum; elsewhere a least-cost matching decides.
    """
    owner = np.argmax(share, axis=-1)
    n = share.shape[-1]
    counts = (owner[..., None] == np.arange(n)).sum(axis=-2)
    if (counts == 2).all():
        return owner
    flat_owner = owner.reshape(-1, share.shape[-2])
    flat_share = share.reshape(-1, share.shape[-2], n)
    ambiguous = np.flatnonzero(~np.all(counts.reshape(-1, n) == 2, axis=1))
    if ambiguous.size:
        cost = -np.log(np.maximum(np.repeat(flat_share[ambiguous], 2, axis=2), 1e-300))
        flat_owner[ambiguous] = _assignments(cost) // 2
    return flat_owner.reshape(owner.shape)


def _per_mode(roots, owner):
    """Least stable root and largest |Im| per mode, from 2n roots of which each mode owns two.

    ``roots`` and ``owner`` (mode index per root) have shape (..., 2n); returns two
    arrays of shape (..., n).
    """
    order = np.argsort(owner, axis=-1, kind="stable")
    pairs = (
        roots[order] if roots.ndim == 1 else np.take_along_axis(roots, order, axis=-1)
    ).reshape(roots.shape[:-1] + (-1, 2))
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
    stack = tuple(range(vectors.ndim - 2))
    modal = vectors[..., :n, :].transpose(
        (vectors.ndim - 2,) + stack + (vectors.ndim - 1,)
    )  # (n modes, ..., 2n roots)
    return _per_mode(roots, _assign_owners(_modal_shares(modal, roots, wheel.omega)))


# --- Φ_z = 0: root locus in c_yy, then Newton -------------------------------------------
#
# Without vertical amplitudes the 2n roots of eq. (10) are those of
#   P(s) = Π Λ_i(s) · f(s),  f = 1 + s c a(s),  a = Σ u_i² / Λ_i,  Λ_i = s² + d_i s + ω_i²
# (u = Φ_y, d = 2ΞΩ, c = c_yy): for one Φ_y row, functions of the scalar c alone. They are
# tabulated against c, and each point takes (nearly always) one Newton step on P
# from the tabulated roots interpolated to its c. P is real, so of each conjugate pair
# only the root in the upper half-plane is iterated; real (overdamped) roots stay real.

_LOCUS_DECADES = (
    10  # starting nodes |c| = 10^(k / _LOCUS_PER_DECADE) N s/m from 1 to 10^10, both signs, and 0
)
_LOCUS_PER_DECADE = 10
_LOCUS_TOL = (
    1e-8  # relative error of the interpolated roots aimed at, checked at each interval's midpoint
)
# relative width under which an interval still missing is left to dense eig (a point falls there
# with a chance of ~1e-6)
_LOCUS_MIN_WIDTH = 1e-6
_NEWTON_TOL = 1e-7  # last step ≤ this × |s|: quadratic convergence leaves an error ~ 1e-14 |s|
_VIETA_TOL = (
    1e-9  # Σ roots = −trace C within this × max |root| (catches two roots converged onto one)
)
_LOCUS_CACHE: dict = {}  # (f, η, Φ_y row) bytes → _RootLocus or None, least recently used first
_LOCUS_CACHE_SIZE = 8
_LOCUS_LOCK = threading.Lock()


def _locus_roots(d, w2, u, c):
    """Roots (K, 2n) of P at the values c (K,), by dense eig;
    at c = 0 each mode's own, −d_i/2 ± j (ω_i² − d_i²/4)^½."""
    n = d.size
    matrix = np.zeros((c.size, 2 * n, 2 * n))
    matrix[:, :n, n:] = np.eye(n)
    matrix[:, n:, :n] = -np.diag(w2)
    matrix[:, n:, n:] = -np.diag(d) - c[:, None, None] * np.outer(u, u)
    roots = np.linalg.eigvals(matrix).astype(complex)
    upper = -0.5 * d + 1j * np.sqrt(w2 - 0.25 * d * d)
    roots[c == 0] = np.concatenate([upper, upper.conj()])
    return roots


def _locus_polish(d, w2, u, c, roots, iterations=8):
    """Newton on P from roots (K, 2n) close to those at c (K,):
    the roots, and where they converged and Vieta holds (K,)."""
    x, y = roots.real.T.copy(), roots.imag.T.copy()
    modes = tuple(v[:, None, None] for v in (d, w2, u**2))
    active, converged = np.arange(c.size), np.zeros(c.size, dtype=bool)
    with np.errstate(all="ignore"):
        for _ in range(iterations):
            xa, ya = x.take(active, axis=1), y.take(active, axis=1)
            sx, sy, _ = _newton_step(xa, ya, *modes, c[active])
            x[:, active], y[:, active] = xa - sx, ya - sy
            done = (sx * sx + sy * sy <= 1e-13**2 * np.maximum(xa * xa + ya * ya, 1.0)).all(axis=0)
            converged[active[done]] = True
            active = active[~done]
        trace = np.sum(d) + c * np.sum(u**2)
        vieta = np.abs(x.sum(axis=0) + trace) + np.abs(y.sum(axis=0)) <= 1e-12 * (
            np.abs(x) + np.abs(y)
        ).sum(axis=0)
    return (x + 1j * y).T, converged & vieta


def _locus_slopes(d, w2, u, c, roots):
    """Slopes ds/dc (K, 2n) of the roots (K, 2n) of P at c (K,).

    On f(s, c) = 0: ds/dc = −(∂f/∂c) / (∂f/∂s) = −s a / (c (a + s a')); at c = 0, where
    the roots are each mode's own, ds/dc = −s u_i² / Λ_i'(s).
    """
    s = roots[..., None]
    with np.errstate(all="ignore"):
        inverse = 1.0 / ((s + d) * s + w2)
        a = (u**2 * inverse).sum(axis=-1)
        da = -(u**2 * (2.0 * s + d) * inverse**2).sum(axis=-1)
        slopes = -roots * a / (c[:, None] * (a + roots * da))
    zero = c == 0
    slopes[zero] = -roots[zero] * np.tile(u**2, 2) / (2.0 * roots[zero] + np.tile(d, 2))
    return slopes


def _continuation(s0, g0, s1, g1):
    """Order of the roots s1 at the right ends of intervals (M, 2n) that continues s0 at the
    left ends, and whether it is unambiguous (M,).

    g = h ds/dc are the slopes times the widths; linear predictions from both ends are
    matched by the nearest root. Where that is not one-to-one the interval is to be split.
    """
    cost = np.abs(s1[:, None, :] - (s0 + g0)[:, :, None]) / (np.abs(s0) + 1.0)[:, :, None]
    cost += np.abs((s1 - g1)[:, None, :] - s0[:, :, None]) / (np.abs(s1) + 1.0)[:, None, :]
    order = np.argmin(np.nan_to_num(cost, nan=np.inf), axis=2)
    return order, np.all(np.sort(order, axis=1) == np.arange(s0.shape[1]), axis=1)


def _miss(guess, exact):
    """(M,) largest relative distance from either root set (M, 2n)
    to the nearest root of the other."""
    distance = np.abs(guess[:, :, None] - exact[:, None, :]) / (np.abs(exact) + 1.0)[:, None, :]
    return np.maximum(distance.min(axis=2).max(axis=1), distance.min(axis=1).max(axis=1))


@dataclass(frozen=True)
class _Intervals:
    """Intervals of a root locus, ascending in c; field k describes interval k.

    Along an interval the 2n roots are cubics in t = (c − left)/(right − left) (Hermite
    interpolants of the roots and slopes at both ends), in the order of the roots at
    the left end.
    """

    left: np.ndarray  # (K,) c at the left end, N s/m
    right: np.ndarray  # (K,)
    cubic: np.ndarray  # (K, 4, 2n) complex coefficients of t⁰ … t³ of each root
    partner: np.ndarray  # (K, 2n) index of the conjugate of each root at the left end
    interpolated: np.ndarray  # (K,) False: the interpolant missed, points there go to dense eig
    members: np.ndarray  # (K, 2n) roots owned at the midpoint: mode 0's two, mode 1's two, …
    prices: np.ndarray  # (K, n) dual prices of those owners (:func:`_owner_prices`)
    steady: np.ndarray  # (K,) the interpolant alone serves (:func:`_steady_intervals`)

    def merged(self, other: _Intervals) -> _Intervals:
        """Both sets of intervals together, ascending."""
        parts = {
            name: np.concatenate([getattr(self, name), getattr(other, name)])
            for name in self.__dataclass_fields__
        }
        by_c = np.argsort(parts["left"])
        return _Intervals(**{name: part[by_c] for name, part in parts.items()})


@dataclass(frozen=True)
class _LocusTable:
    """The intervals of a locus arranged for :func:`_locus_eigenvalues` (points on the last axis).

    Of each conjugate pair only the upper root is interpolated, so an interval has R
    representatives (the upper roots and the real ones, padded to the same R for all).
    """

    left: np.ndarray  # (K,) left ends, ascending
    scale: np.ndarray  # (K,) 1/(right − left); NaN where the interval goes to dense eig
    coefficients: np.ndarray  # (4, 2, R, K) real and imaginary coefficients of t⁰ … t³
    single: np.ndarray  # (R, K) the representative is one root (real) or padding, not a pair
    expand: np.ndarray  # (2n, K) the 2n roots as indices into [representatives, their conjugates]
    members: (
        np.ndarray
    )  # (2n, K) representatives of mode 0's two roots, mode 1's, … at the midpoint
    pair_modes: np.ndarray  # (2n, 1) the mode of each member: 0, 0, 1, 1, …
    prices: np.ndarray  # (n, K) dual prices of those owners
    modes: tuple  # 2ΞΩ, Ω², Φ_y² of the coupled modes, each (n, 1, 1)
    sums: tuple  # Σ 2ξω and Σ Φ_y²: trace C = Σ 2ξω + c Σ Φ_y²
    coupled: np.ndarray  # (all modes,) which modes have Φ_y ≠ 0
    alone: tuple  # growth and ω_d of every mode on its own (1/s, rad/s)
    # For :func:`_interpolated_eigenvalues`: (K,) the interpolant alone serves the interval
    # (:func:`_steady_intervals`); (K, 4, 2, 2n) the coefficients of t⁰ … t³ of Re and Im of
    # the roots each mode owns at the midpoint (mode 0's two, mode 1's two, …); and left,
    # scale, steady as lists, for one point
    steady: np.ndarray
    owned: np.ndarray
    left_list: list
    scale_list: list
    steady_list: list
    owned_rows: dict = field(default_factory=dict, compare=False)  # k → ``owned[k]`` as lists

    @classmethod
    def of(cls, intervals: _Intervals, locus: _RootLocus) -> _LocusTable:
        n = locus.d.size
        representatives, expand, single, size = _representatives(intervals, n)
        cubic = np.take_along_axis(intervals.cubic, representatives[:, None, :], 2)  # (K, 4, R)
        owned = np.take_along_axis(intervals.cubic, intervals.members[:, None, :], 2)
        scale = np.where(intervals.interpolated, 1.0 / (intervals.right - intervals.left), np.nan)
        return cls(
            left=intervals.left,
            scale=scale,
            coefficients=np.ascontiguousarray(
                np.stack([cubic.real, cubic.imag]).transpose(2, 0, 3, 1)
            ),
            single=np.ascontiguousarray((single | (cubic[:, 0].imag == 0)).T),
            expand=np.ascontiguousarray(expand.T),
            members=np.ascontiguousarray(
                (np.take_along_axis(expand, intervals.members, 1) % size).T
            ),
            pair_modes=np.repeat(np.arange(n), 2)[:, None],
            prices=np.ascontiguousarray(intervals.prices.T),
            modes=tuple(v[:, None, None] for v in (locus.d, locus.w2, locus.u**2)),
            sums=(_fold_sum(locus.d), _fold_sum(locus.u**2)),
            coupled=locus.coupled,
            alone=locus.alone,
            steady=intervals.steady,
            owned=np.stack([owned.real, owned.imag], axis=2),
            left_list=intervals.left.tolist(),
            scale_list=scale.tolist(),
            steady_list=intervals.steady.tolist(),
        )

    def start(self, c):
        """Interpolated representatives at c (P,): real and imaginary parts (R, P) each,
        the interval of each point (P,) and whether it has one that is not left to eig."""
        k = self.left.searchsorted(c, side="right") - 1  # −1 below the first: t < 0 in the last
        t = (c - self.left[k]) * self.scale[k]
        usable = (t >= 0.0) & (t <= 1.0)  # False for NaN
        p = self.coefficients.take(
            k, axis=-1
        )  # take, not [..., k]: keeps the points axis contiguous
        s = ((p[3] * t + p[2]) * t + p[1]) * t + p[0]
        return s[0], s[1], k, usable


def _representatives(intervals: _Intervals, n):
    """Per interval (K): the representatives (K, R) — upper and real roots first in root
    order, padded with the first —, the 2n roots as indices into [representatives,
    conjugates] (K, 2n), which representatives are padding (K, R), and R."""
    lower = intervals.cubic[:, 0].imag < 0
    count = 2 * n - lower.sum(axis=1)
    size = int(count[intervals.interpolated].max(initial=n))
    order = np.argsort(lower, axis=1, kind="stable")
    position = np.argsort(order, axis=1)
    padding = np.arange(size) >= count[:, None]
    representatives = np.where(padding, order[:, :1], order[:, :size])
    expand = np.where(lower, size + np.take_along_axis(position, intervals.partner, 1), position)
    return representatives, expand, padding, size


def _hermite(c0, s0, ds0, c1, s1, ds1):
    """Cubics (4, M, 2n) in t through the roots s0, s1 (M, 2n) with slopes ds/dc at c0, c1 (M,).

    The roots at c1 are first matched to those at c0 (:func:`_continuation`); a real
    root at c0 stays real and a lower one is its partner's conjugate, exactly. Returns
    the cubics, each root's partner at c0 and whether the matching was unambiguous (M,).
    """
    h = (c1 - c0)[:, None]
    order, continued = _continuation(s0, h * ds0, s1, h * ds1)
    s1, g1, g0 = np.take_along_axis(s1, order, 1), h * np.take_along_axis(ds1, order, 1), h * ds0
    cubic = np.stack([s0, g0, 3.0 * (s1 - s0) - 2.0 * g0 - g1, 2.0 * (s0 - s1) + g0 + g1])
    partner = np.argmax(s0[:, :, None] == s0.conj()[:, None, :], axis=2)
    cubic = np.where(s0.imag < 0, np.take_along_axis(cubic, partner[None], 2).conj(), cubic)
    return np.where(s0.imag == 0, cubic.real, cubic), partner, continued


@dataclass
class _Nodes:
    """Ends of intervals still to be checked: c (M,), the roots there and their slopes (M, 2n)."""

    c: np.ndarray
    roots: np.ndarray
    slopes: np.ndarray

    @classmethod
    def at(cls, d, w2, u, c, roots=None):
        roots = _locus_roots(d, w2, u, c) if roots is None else roots
        return cls(c, roots, _locus_slopes(d, w2, u, c, roots))

    def pick(self, mask):
        return _Nodes(self.c[mask], self.roots[mask], self.slopes[mask])

    def then(self, other):
        return _Nodes(
            *(
                np.concatenate([a, b])
                for a, b in zip(
                    (self.c, self.roots, self.slopes), (other.c, other.roots, other.slopes)
                )
            )
        )


def _locus_intervals(d, w2, u, c0, c1) -> _Intervals:
    """The intervals of the locus between the nodes c0 and c1 (M,), each on its own.

    Each interval is halved until the cubic's midpoint is within _LOCUS_TOL of the
    roots there (Newton from it, or dense eig); an interval still missing at
    _LOCUS_MIN_WIDTH (two real roots merging into a pair: ds/dc infinite) is left to
    dense eig. The owners of the roots are those at each interval's midpoint.
    """
    left, right = _Nodes.at(d, w2, u, c0), _Nodes.at(d, w2, u, c1)
    kept = []
    while left.c.size:
        cubic, partner, continued = _hermite(
            left.c, left.roots, left.slopes, right.c, right.roots, right.slopes
        )
        middle = 0.5 * (left.c + right.c)
        guess = cubic[0] + cubic[1] / 2 + cubic[2] / 4 + cubic[3] / 8
        exact, polished = _locus_polish(d, w2, u, middle, guess)
        exact[~polished] = _locus_roots(d, w2, u, middle[~polished])
        with np.errstate(invalid="ignore"):
            good = (
                continued
                & np.all(np.isfinite(cubic), axis=(0, 2))
                & (_miss(guess, exact) <= _LOCUS_TOL)
            )
        narrow = right.c - left.c <= _LOCUS_MIN_WIDTH * np.maximum(np.abs(left.c), np.abs(right.c))
        keep = good | narrow
        members, prices = _midpoint_owners(d, w2, u, guess[keep], good[keep])
        cubic_kept = cubic[:, keep]
        kept.append(
            _Intervals(
                left.c[keep],
                right.c[keep],
                cubic_kept.swapaxes(0, 1),
                partner[keep],
                good[keep],
                members,
                prices,
                good[keep] & _steady_intervals(d, w2, u, cubic_kept, members, prices),
            )
        )
        split = ~keep
        half = _Nodes.at(d, w2, u, middle[split], exact[split])
        left, right = left.pick(split).then(half), half.then(right.pick(split))
    intervals = kept[0]
    for more in kept[1:]:
        intervals = intervals.merged(more)
    return intervals


def _energies(d, w2, u, roots):
    """Participation of each mode in each root before normalising, |w_i|² (ω_i² + |s|²)
    with w = Λ⁻¹ Φ_y: roots (..., 2n) → (..., 2n, n)."""
    s = roots[..., None]
    with np.errstate(all="ignore"):
        return u**2 * (w2 + np.abs(s) ** 2) / np.abs((s + d) * s + w2) ** 2


# points along an interval, t in [0, 1], at which _steady_intervals checks the interpolant
_STEADY_CHECKS = np.linspace(0.0, 1.0, 5)


def _steady_intervals(d, w2, u, cubic, members, prices) -> np.ndarray:
    """(M,) intervals whose interpolated roots need no per-point checks: at each of
    _STEADY_CHECKS along the cubics (4, M, 2n) the checks :func:`_locus_eigenvalues`
    makes per point after Newton pass — roots of a pair stay off the real axis, the shares
    are finite and the midpoint's owners ``members`` (M, 2n) are optimal under their
    ``prices`` (M, n). Those prices lie well inside the set where they hold, so they
    hold between the checks too.
    """
    steady = np.ones(members.shape[0], dtype=bool)
    side = np.sign(cubic[0].imag)  # +1 upper, −1 lower, 0 real (a real root stays real)
    slots = np.arange(members.shape[1])
    pair_modes = slots // 2  # the mode owning each member: 0, 0, 1, 1, …
    for t in _STEADY_CHECKS:
        roots = ((cubic[3] * t + cubic[2]) * t + cubic[1]) * t + cubic[0]
        priced = _energies(d, w2, u, roots) * prices[:, None, :]  # (M, 2n roots, n modes)
        best = priced.max(axis=2)  # NaN where any is
        at_members = np.take_along_axis(priced, members[:, :, None], 1)  # (M, 2n, n)
        optimal = (at_members[:, slots, pair_modes] >= at_members.max(axis=2)).all(axis=1)
        steady &= optimal & (np.sign(roots.imag) == side).all(axis=1)
        steady &= ((best > 0) & (best < np.inf)).all(axis=1)
    return steady


def _midpoint_owners(d, w2, u, roots, interpolated):
    """Owners of the roots (M, 2n) at the midpoints of M intervals, as :func:`_Intervals`'s
    ``members`` and ``prices``, which :func:`_optimal_owners` checks point by point."""
    energy = _energies(d, w2, u, roots)
    share = np.where(interpolated[:, None, None], energy / energy.sum(axis=-1, keepdims=True), 1.0)
    owners = _assign_owners(share)
    return np.argsort(owners, axis=1, kind="stable"), _owner_prices(share, owners)


@dataclass(frozen=True)
class _Built:
    """What a locus has built, published as one object so that readers never see a table
    without the flags that say what it holds, or the reverse."""

    intervals: _Intervals | None
    table: _LocusTable | None
    segments: np.ndarray  # (segments,) built
    ready: (
        np.ndarray
    )  # (nodes,) by searchsorted in the segment starts: below them, then each segment built
    complete: bool = False  # every segment built: nothing left to check


class _RootLocus:
    """The roots of P against c for one Φ_y row, tabulated segment by segment on first use.

    The segments lie between fixed nodes (|c| = 10^(k / _LOCUS_PER_DECADE) N s/m up to
    10^_LOCUS_DECADES, both signs, and 0); each is built on its own
    (:func:`_locus_intervals`), the first time a point falls in it, so a segment's table,
    and a point's result, do not depend on which others were needed before. Modes without
    lateral amplitude keep their own roots, −d_i/2 ± j (ω_i² − d_i²/4)^½, and are left out.
    Safe to share between threads: builds hold a lock, and what is built is replaced whole.
    """

    def __init__(self, d, w2, u):
        self.coupled, self.alone = u != 0, (-0.5 * d, np.sqrt(w2 - 0.25 * d * d))
        self.d, self.w2, self.u = d[self.coupled], w2[self.coupled], u[self.coupled]
        magnitudes = 10.0 ** (
            np.arange(_LOCUS_DECADES * _LOCUS_PER_DECADE + 1) / _LOCUS_PER_DECADE
        )
        self.nodes = np.concatenate([-magnitudes[::-1], [0.0], magnitudes])
        ready = np.zeros(self.nodes.size, dtype=bool)
        ready[0] = True  # nothing to build below the first node
        self._built = _Built(None, None, np.zeros(self.nodes.size - 1, dtype=bool), ready)
        self._lock = threading.Lock()

    @property
    def built(self) -> np.ndarray:
        """(segments,) which segments are built."""
        return self._built.segments

    def table(self, c) -> _LocusTable:
        """The table, with every segment that a value of c (P,) falls in built
        (the last one also for c above or NaN)."""
        built = self._built  # read once: the table and its flags belong together
        if built.complete:
            return built.table
        place = self.nodes[:-1].searchsorted(c, side="right")
        if not built.ready[place].all():
            with self._lock:
                built = self._built
                missing = np.flatnonzero(
                    ~built.segments & np.isin(np.arange(1, self.nodes.size), place)
                )
                if missing.size:
                    built = self._built = self._add(built, missing)
        return built.table

    def _add(self, built: _Built, segments) -> _Built:
        """``built`` with the segments (indices) added."""
        intervals = _locus_intervals(
            self.d, self.w2, self.u, self.nodes[segments], self.nodes[segments + 1]
        )
        if built.intervals is not None:
            intervals = built.intervals.merged(intervals)
        done, ready = built.segments.copy(), built.ready.copy()
        done[segments], ready[segments + 1] = True, True
        return _Built(intervals, _LocusTable.of(intervals, self), done, ready, bool(done.all()))


def _repeated_modes(d, w2):
    """Whether two modes share ω and 2ξω (to 1e-9): their roots then sit on poles of
    1 + s c a(s), where Λ⁻¹ Φ_y is no eigenvector, so dense eig has to decide."""
    w = np.sqrt(w2)
    close = (np.abs(w[:, None] - w) <= 1e-9 * w) & (np.abs(d[:, None] - d) <= 1e-9 * w)
    return np.count_nonzero(close) > w.size


def _root_locus(wheel: ModalBasis, row: int):
    """The locus of wheel table row ``row`` (Φ_z = 0), whose segments are built where
    points need them (a few loci are cached); None where there is none (no mode with
    Φ_y ≠ 0, or repeated modes)."""
    key = wheel.row_keys[row]
    with _LOCUS_LOCK:
        if key in _LOCUS_CACHE:
            locus = _LOCUS_CACHE.pop(key)
        else:
            d, w2, u = wheel.modal_damping, wheel.omega**2, wheel.phi_y[row]
            coupled = u != 0
            possible = coupled.any() and not _repeated_modes(d[coupled], w2[coupled])
            locus = _RootLocus(d, w2, u) if possible else None
        _LOCUS_CACHE[key] = locus
        while len(_LOCUS_CACHE) > _LOCUS_CACHE_SIZE:
            del _LOCUS_CACHE[next(iter(_LOCUS_CACHE))]
    return locus


def tabulate(wheel: ModalBasis) -> None:
    """Build the root loci of the wheel's table rows in full now (about 0.4 s per row for 8
    modes), so that no later call of :func:`batch_eigenvalues` pays for a segment: for
    real-time callers. The results are the same either way."""
    for row in range(len(wheel.phi_y)):
        locus = _root_locus(wheel, row)
        if locus is not None:
            locus.table(locus.nodes)


def _interpolated_on_locus(wheel: ModalBasis, c: float, u, z):
    """:func:`_interpolated_point` of one point (c_yy, its Φ_y and Φ_z), where it is on a
    locus and served by its table: growth and ω_d lists (n), else None."""
    row = _locus_row(wheel, u, z)
    locus = _root_locus(wheel, row) if row >= 0 else None
    return None if locus is None else _interpolated_point(locus.table(c), c)


def _locus_row(wheel: ModalBasis, u, z) -> int:
    """:func:`_locus_rows` of one point (u, z of n values): a row index or −1."""
    if z.tobytes() != bytes(z.nbytes) and z.any():  # the bytes of +0.0 first: the faster
        return -1
    values = u.tobytes()  # equal bytes: equal values (else the row is found by value, or not)
    for row, (*_, candidate) in enumerate(wheel.row_keys):
        if values == candidate:
            return row
    return _locus_rows(wheel, u.reshape(1, -1), z.reshape(1, -1)).item()


def _locus_rows(wheel: ModalBasis, u, z):
    """The wheel table row equal to each point's Φ_y where its Φ_z is 0, else −1
    (u, z (..., n) → (...))."""
    on_row = ((u[..., None, :] == wheel.phi_y) & (z[..., None, :] == 0)).all(axis=-1)
    if len(wheel.phi_y) == 1:
        return np.where(on_row[..., 0], 0, -1)
    return np.where(on_row.any(axis=-1), on_row.argmax(axis=-1), -1)


def _newton_step(x, y, d, w2, u2, c):
    """Newton step P/P' at s = x + jy (each (R, P)), in real arithmetic.

    With Λ_i' = 2s + d_i, a = Σ u_i²/Λ_i and a' = −Σ u_i² Λ_i'/Λ_i²: P'/P = G + f'/f,
    G = Σ Λ_i'/Λ_i, f = 1 + c s a, f' = c (a + s a'), so the step is f / (G f + f').
    d, w2, u2 (n, 1, 1), c (P,). Returns the step's real and imaginary parts (R, P) and
    the weights u_i²/|Λ_i|² (n, R, P): |w_i|² of the root's displacement w = Λ⁻¹ Φ_y.
    """
    t, y2 = 2.0 * x + d, 2.0 * y  # Λ' = t + j y2
    lr = (x * x - y * y + w2) + d * x  # Λ = lr + j li
    li = y * t
    q = 1.0 / (lr * lr + li * li)
    w = u2 * q
    terms = np.empty(
        lr.shape[:1] + (6,) + lr.shape[1:]
    )  # modes first: the fold adds contiguous halves
    gr = np.multiply(t * lr + y2 * li, q, out=terms[:, 0])  # Λ'/Λ = gr + j gi
    gi = np.multiply(y2 * lr - t * li, q, out=terms[:, 1])
    np.multiply(w, lr, out=terms[:, 2])  # u²/Λ = w (lr − j li)
    np.multiply(w, li, out=terms[:, 3])
    np.multiply(w, gr * lr + gi * li, out=terms[:, 4])  # u² Λ'/Λ² = w (gr + j gi)(lr − j li)
    np.multiply(w, gi * lr - gr * li, out=terms[:, 5])
    g_r, g_i, a_r, a_i, b_r, b_i = _fold_sum(terms)  # G; a = a_r − j a_i; a' = −(b_r + j b_i)
    f_r, f_i = 1.0 + c * (x * a_r + y * a_i), c * (y * a_r - x * a_i)
    p_r, p_i = c * (a_r - (x * b_r - y * b_i)), -c * (a_i + (x * b_i + y * b_r))  # f'
    d_r, d_i = (g_r * f_r - g_i * f_i) + p_r, (g_r * f_i + g_i * f_r) + p_i  # G f + f'
    m = 1.0 / (d_r * d_r + d_i * d_i)
    return (f_r * d_r + f_i * d_i) * m, (f_i * d_r - f_r * d_i) * m, w


def _owner_prices(share, owners):
    """Dual prices μ (..., n) under which the owners (..., 2n) are optimal for the shares
    (..., 2n roots, n modes).

    Owners maximise Σ log share over the assignments of two roots per mode exactly when
    prices exist under which each root's owner maximises share × μ (LP duality), i.e.
    log μ_b − log μ_a ≤ d(a, b), the cheapest chain of moves of roots from mode a to mode b
    (:func:`_move_lengths`, :func:`_shortest_paths`). The prices taken, the mean distance
    from each mode minus the mean distance to it, lie well inside that set, so they also
    hold at points near the one they were found at.
    """
    distance = _shortest_paths(_move_lengths(share, owners))
    return np.exp(0.5 * (distance.mean(axis=-2) - distance.mean(axis=-1)))


def _move_lengths(share, owners):
    """(..., n, n): the least log-share lost by moving one of mode a's roots to mode b."""
    n = share.shape[-1]
    log = np.log(np.maximum(share, 1e-300))
    loss = np.take_along_axis(log, owners[..., None], -1) - log  # (..., 2n roots, n modes)
    by_mode = np.argsort(owners, axis=-1, kind="stable")[
        ..., None
    ]  # mode 0's two roots, mode 1's, …
    return np.take_along_axis(loss, by_mode, -2).reshape(loss.shape[:-2] + (n, 2, n)).min(axis=-2)


def _shortest_paths(length):
    """Floyd–Warshall on edge lengths (..., n, n): the shortest distances."""
    for m in range(length.shape[-1]):
        length = np.minimum(length, length[..., :, m : m + 1] + length[..., m : m + 1, :])
    return length


def _optimal_owners(energy, members, pair_modes, prices):
    """Whether the owners ``members`` maximise the total log-participation (P,),
    where the shares are finite (R, P).

    ``energy`` (n modes, R, P) the representatives' participation before normalising
    per root; ``members`` (2n, P) the representatives of mode 0's two roots, mode 1's,
    …, as flat indices into (R, P); ``pair_modes`` (2n, 1) their modes (0, 0, 1, 1, …);
    ``prices`` (n, P) their dual prices. They are the optimum of :func:`_assign_owners`
    where each root's owner maximises its share × price (:func:`_owner_prices`).
    """
    n, size, points = energy.shape
    priced = energy * prices[:, None, :]
    best = priced.max(axis=0)  # NaN where any is
    own = priced.reshape(-1)[members + pair_modes * (size * points)]  # (2n, P)
    return (own >= best.reshape(-1)[members]).all(axis=0), (best > 0.0) & (best < np.inf)


def _locus_eigenvalues(locus: _RootLocus, c, max_iterations):
    """Eq. (10) with Φ_z = 0 at points c (P,) on one locus: growth and ω_d (P, n),
    and which points were solved (P,).

    Newton from the interpolated roots, each point until its own steps are below
    _NEWTON_TOL; solved where that happened, the pairs stayed off the real axis and
    Vieta's Σ roots = −trace C holds (the caller's dense eig does the rest). Roots
    belong to the modes owning them at the interval's midpoint where that is optimal
    for the point, else to those a least-cost matching gives.
    """
    table = locus.table(c)  # built where c needs it
    x, y, k, usable = table.start(c)
    n, (size, points) = len(table.modes[0]), x.shape
    active = usable.nonzero()[0]
    weights = np.zeros((n, size, points))  # u_i²/|Λ_i|² at the last iterate
    converged = np.zeros(points, dtype=bool)
    with np.errstate(all="ignore"):
        for _ in range(max_iterations):
            if active.size == 0:
                break
            every = active.size == points  # all points (the first step, mostly): no copies
            xa, ya = (
                (x, y) if every else (x.take(active, axis=1), y.take(active, axis=1))
            )  # take, not [:, active]: contiguous
            sx, sy, w = _newton_step(xa, ya, *table.modes, c if every else c[active])
            # NaN counts as done here, and fails the checks below
            done = ~(sx * sx + sy * sy > _NEWTON_TOL**2 * np.maximum(xa * xa + ya * ya, 1.0)).any(
                axis=0
            )
            if every:
                x, y, weights = xa - sx, ya - sy, w
            else:
                x[:, active], y[:, active], weights[:, :, active] = xa - sx, ya - sy, w
            converged[active[done]] = True
            active = active[~done]
        flat = table.members.take(k, axis=1) * points + np.arange(
            points
        )  # the representative of each of the 2n roots, by mode
        owned_x = x.reshape(-1)[flat]
        trace = table.sums[0] + c * table.sums[1]  # Σ Re(roots), over all 2n whatever the padding
        converged &= np.abs(_fold_sum(owned_x) + trace) <= _VIETA_TOL * (
            np.abs(x) + np.abs(y)
        ).max(axis=0)
        energy = weights * (table.modes[1] + (x * x + y * y))  # participation, not normalised
        optimal, finite = _optimal_owners(
            energy, flat, table.pair_modes, table.prices.take(k, axis=1)
        )
        converged &= (((y > 0) | table.single.take(k, axis=1)) & finite).all(
            axis=0
        )  # pairs off the real axis, finite shares
    pairs_x, pairs_y = (
        owned_x.reshape(n, 2, points),
        np.abs(y.reshape(-1)[flat]).reshape(n, 2, points),
    )
    growth = np.maximum(pairs_x[:, 0], pairs_x[:, 1]).T  # the larger of each mode's two roots
    omega_d = np.maximum(pairs_y[:, 0], pairs_y[:, 1]).T
    for j in (converged & ~optimal).nonzero()[0]:
        expand = table.expand[:, k[j]]
        roots = np.concatenate([x[:, j] + 1j * y[:, j], x[:, j] - 1j * y[:, j]])[expand]
        share = energy[:, expand % size, j].T
        growth[j], omega_d[j] = _per_mode(
            roots, _assign_owners(share / share.sum(axis=1, keepdims=True))
        )
    return (*_with_alone(table, growth, omega_d), converged)


def _with_alone(table: _LocusTable, growth, omega_d):
    """Growth and ω_d (P, coupled modes) completed with the modes without lateral amplitude,
    each on its own: (P, all modes)."""
    if growth.shape[1] == table.coupled.size:
        return growth, omega_d
    full = [np.repeat(alone[None], len(growth), axis=0) for alone in table.alone]
    full[0][:, table.coupled], full[1][:, table.coupled] = growth, omega_d
    return full


def _interpolated_eigenvalues(table: _LocusTable, c):
    """Eq. (10) with Φ_z = 0 at points c (P,) from the interpolated roots alone, where the
    table's interval is steady (:func:`_steady_intervals`): growth and ω_d (P, n), and
    which points were served (P,).

    The roots are within _LOCUS_TOL × (|λ| + 1) of the exact ones (1e-8: ~3e-4 dB/s in a
    growth rate at 1 kHz), against ~1e-14 after :func:`_locus_eigenvalues`' Newton steps,
    in about 15 array operations whatever the number of points.
    """
    k = table.left.searchsorted(c, side="right") - 1
    t = (c - table.left[k]) * table.scale[k]
    served = (t >= 0.0) & (t <= 1.0) & table.steady[k]
    t = t[:, None, None]
    p0, p1, p2, p3 = table.owned[k].swapaxes(0, 1)  # (P, 2, 2n) each: Re, Im of mode 0's two…
    pairs = (((p3 * t + p2) * t + p1) * t + p0).reshape(c.size, 2, -1, 2).max(axis=-1)
    return (*_with_alone(table, pairs[:, 0], pairs[:, 1]), served)  # pairs: (P, Re/Im, n)


def _interpolated_point(table: _LocusTable, c: float):
    """:func:`_interpolated_eigenvalues` of one point in Python floats — the same operations
    in the same order, so the same bits — as growth and ω_d lists (n), or None where the
    point is not served. For the monitor's one-sample assessment (issue 11: ≤ 150 µs), where
    numpy's per-call cost makes the array form take ~25 µs of numpy calls for one point."""
    k = bisect.bisect_right(table.left_list, c) - 1
    t = (c - table.left_list[k]) * table.scale_list[k]
    if not (0.0 <= t <= 1.0 and table.steady_list[k]):
        return None
    rows = table.owned_rows.get(k)
    if rows is None:  # the interval's coefficients as lists, kept once used
        rows = table.owned_rows[k] = table.owned[k].reshape(4, -1).tolist()
    p0, p1, p2, p3 = rows  # Re of the 2n members, then Im
    roots = [((d * t + c2) * t + b) * t + a for a, b, c2, d in zip(p0, p1, p2, p3)]
    # the larger of each mode's two, as numpy's maximum
    pairs = [a if a >= b else b for a, b in zip(roots[0::2], roots[1::2])]
    n = len(pairs) // 2
    growth, omega_d = pairs[:n], pairs[n:]
    if n < table.coupled.size:  # the modes without lateral amplitude, on their own
        full_growth, full_omega = (alone.tolist() for alone in table.alone)
        for i, mode in enumerate(table.coupled.nonzero()[0].tolist()):
            full_growth[mode], full_omega[mode] = growth[i], omega_d[i]
        growth, omega_d = full_growth, full_omega
    return growth, omega_d


_BLOCK = (
    256  # points per block of stacked dense eig: keeps the (points, 2n, 2n) temporaries in cache
)
_LOCUS_BLOCK = (
    512  # points per block on a locus: (n, R, points) temporaries against per-call overhead
)


def batch_eigenvalues(
    wheel: ModalBasis,
    lin: ContactLinearisation,
    phi_y,
    phi_z,
    max_iterations=30,
    polish: bool = True,
):
    """Eigenvalues of eq. (10) for P operating points at once.

    ``lin`` holds arrays of shape (P,), ``phi_y``/``phi_z`` shape (P, n). Points whose
    Φ_z is 0 and whose Φ_y is a row of the wheel's table (always, for a wheel without
    offset-dependent amplitudes) take the root locus of that row: det(s²I + sC + K)
    depends on c_yy alone, its 2n roots are tabulated against c_yy (a segment of a
    tenth of a decade, the first time a point falls in it: 10–40 ms for a few segments,
    0.4 s for all 202), and a point takes Newton steps (at most ``max_iterations``) from
    the roots interpolated to its c_yy, in every regime (real, overdamped roots included).
    Other points (vertical amplitudes, Φ_y between table rows), and any point not solved
    on its locus, take stacked dense eig (:func:`coupled_eigenvalues`). Without ``polish``
    a point on a locus takes the interpolated roots as they are where its interval is
    steady (:func:`_interpolated_eigenvalues`: within 1e-8 (|λ| + 1), no Newton step).
    Each point's result depends on its own inputs only, bit for bit, whatever the batch
    around it. Returns (growth 1/s, damped ω rad/s), each of shape (P, n).
    """
    n = wheel.size
    c = _as_points(lin.c_yy)
    phi_y, phi_z = np.asarray(phi_y, dtype=float), np.asarray(phi_z, dtype=float)
    if c.size == 1 and not polish:  # one point served by the table: the same, in floats
        point = _interpolated_on_locus(wheel, c.item(), phi_y, phi_z)
        if point is not None:
            return np.array(point[:1]), np.array(point[1:])
    rows = _locus_rows(wheel, phi_y, phi_z)
    rows = rows if rows.shape == c.shape else np.broadcast_to(rows, c.shape)
    growth = np.empty(c.shape + (n,))
    omega_d = np.empty(c.shape + (n,))
    solved = np.zeros(c.shape, dtype=bool)
    for row in range(len(wheel.phi_y)):
        points = (rows == row).nonzero()[0]
        locus = _root_locus(wheel, row) if points.size else None
        for start in range(0, points.size if locus else 0, _LOCUS_BLOCK):
            block = points[start : start + _LOCUS_BLOCK]
            if not polish:
                growth[block], omega_d[block], solved[block] = _interpolated_eigenvalues(
                    locus.table(c[block]), c[block]
                )
                block = block[~solved[block]]
            if block.size:
                growth[block], omega_d[block], solved[block] = _locus_eigenvalues(
                    locus, c[block], max_iterations
                )
    rest = (~solved).nonzero()[0]
    if rest.size:  # off the loci, or not solved on one
        kzz = np.broadcast_to(np.asarray(lin.k_zz, dtype=float), c.shape)
        kyz = np.broadcast_to(np.asarray(lin.k_yz, dtype=float), c.shape)
        u = np.broadcast_to(phi_y, c.shape + (n,))
        z = np.broadcast_to(phi_z, c.shape + (n,))
        for start in range(0, rest.size, _BLOCK):
            block = rest[start : start + _BLOCK]
            stack = ContactLinearisation(kzz[block], c[block], kyz[block], np.nan)
            growth[block], omega_d[block] = coupled_eigenvalues(wheel, stack, u[block], z[block])
    return growth, omega_d


def loop_gains(wheel: ModalBasis, lin: ContactLinearisation, phi_y, phi_z, omega):
    """Loop gains (H, H1, H2) of the lateral contact force over circular frequencies ω
    (Appendix B).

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


def loop_gain_crossing(
    wheel: ModalBasis, lin: ContactLinearisation, phi_y, phi_z, mode: int, points=4001
):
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
        from scipy.optimize import brentq  # imported on use: scipy.optimize takes 0.3 s to import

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
        return np.atleast_1d(
            critical_creepage(
                self.speed_m_s, self.load_n, self.mu_s, self.gamma_s_per_m, self.contact
            )
        )

    @property
    def unstable(self) -> np.ndarray:
        """(P,) True where at least one mode is unstable."""
        return (self.growth_rate_db_s > 0).any(axis=1)

    @property
    def max_growth_rate_db_s(self) -> np.ndarray:
        return self.growth_rate_db_s.max(axis=1)

    @property
    def predicted_index(self) -> np.ndarray:
        """(P,) index of the fastest-growing mode, −1 where stable."""
        return np.where(self.unstable, self.growth_rate_db_s.argmax(axis=1), -1)


def _check_method(method: str):
    if method not in METHODS:
        raise ValueError(f"method {method!r} must be one of {', '.join(METHODS)}")


SOLVERS = ("interpolated", "secular", "dense")


class _Linearised:
    """:func:`linearise` at operating points, c_yy (eq. 12, as :func:`lateral_damping` gives it)
    at once and k_zz, k_yz only when read: points on a root locus need c_yy alone."""

    def __init__(self, contact: ContactLaw, *point):
        self._contact, self._point = contact, point
        if point[0].size == 1:  # one point: in floats, the same bits, several times faster
            self.__dict__["_all"] = lin = linearise(*(v.item() for v in point), contact)
            self.c_yy = np.array([lin.c_yy])
        else:
            self.c_yy = lateral_damping(*point, contact)

    @cached_property
    def _all(self) -> ContactLinearisation:
        return linearise(*self._point, self._contact)

    @property
    def k_zz(self):
        return self._all.k_zz

    @property
    def k_yz(self):
        return self._all.k_yz


def _growth_and_frequency(wheel, lin, phi_y, phi_z, method, solver):
    if method == "approximate":
        growth = approximate_growth_rates(wheel, lin.c_yy, phi_y)
        return growth, np.broadcast_to(wheel.omega, growth.shape)
    if solver == "dense":
        return coupled_eigenvalues(wheel, lin, phi_y, phi_z)
    return batch_eigenvalues(wheel, lin, phi_y, phi_z, polish=solver == "secular")


def _check_solver(solver: str):
    if solver not in SOLVERS:
        raise ValueError(f"solver {solver!r} must be one of {', '.join(SOLVERS)}")


def analyse(
    wheel: ModalBasis,
    contact: ContactLaw,
    point: OperatingPoint,
    method: str = "coupled",
    solver: str = "interpolated",
) -> Stability:
    """Stability of every mode at one operating point: eq. (14)–(15) or eq. (10).

    ``solver`` for the coupled method, as in :func:`analyse_batch`: "interpolated" (the
    root-locus table's roots, within 1e-8 (|λ| + 1) of the exact ones; the fastest),
    "secular" (those after Newton, ~1e-14) or "dense" (eig of the state matrix).
    """
    _check_method(method)
    _check_solver(solver)
    p = point
    lin = linearise(p.alpha_rad, p.speed_m_s, p.load_n, p.mu_s, p.gamma_s_per_m, contact)
    phi_y, phi_z = wheel.amplitudes(p.lateral_offset_m)
    interpolated = method == "coupled" and solver == "interpolated"
    point = _interpolated_on_locus(wheel, lin.c_yy, phi_y, phi_z) if interpolated else None
    if point is not None:  # batch_eigenvalues' result without its (1, n) arrays
        growth, omega_d = np.array(point[0]), np.array(point[1])
    else:
        growth, omega_d = _growth_and_frequency(wheel, lin, phi_y, phi_z, method, solver)
        growth, omega_d = growth.reshape(-1), omega_d.reshape(-1)  # one point's (n,)
    alpha_c = float(critical_creepage(p.speed_m_s, p.load_n, p.mu_s, p.gamma_s_per_m, contact))
    if method == "approximate":
        damping = -2.0 * growth / wheel.omega
    else:
        damping = -2.0 * growth / np.hypot(growth, omega_d)
    return Stability(
        operating_point=p,
        method=method,
        names=wheel.names,
        alpha_c_rad=None if math.isnan(alpha_c) else alpha_c,
        linearisation=lin,
        natural_frequency_hz=wheel.natural_frequency_hz,
        frequency_hz=omega_d / (2.0 * np.pi),
        damping=damping,
        critical_damping=max(-float(lin.c_yy), 0.0) * phi_y**2 / wheel.omega,
        growth_rate_db_s=_DB_PER_NEPER * growth,
    )


def analyse_point(
    wheel: ModalBasis,
    contact: ContactLaw,
    alpha_rad: float,
    speed_m_s: float,
    load_n: float,
    mu_s: float,
    gamma_s_per_m: float,
    lateral_offset_m: float = 0.0,
    method: str = "coupled",
    solver: str = "secular",
) -> tuple[list[float], list[float]]:
    """:func:`analyse_batch` of one operating point given as floats (SI): its growth rates
    (dB/s) and frequencies (Hz) per mode as lists, the same bit for bit as the batch's row.

    The interpolated solver's point on a locus takes Python floats throughout (about 40 µs
    against 100 µs through the batch's (1, n) arrays): the live monitor's one-sample
    assessment (issue 11: ≤ 150 µs median). Other points go through :func:`analyse_batch`.
    """
    if method == "coupled" and solver == "interpolated":
        c_yy = lateral_damping(alpha_rad, speed_m_s, load_n, mu_s, gamma_s_per_m, contact)
        phi_y, phi_z = wheel.amplitudes(lateral_offset_m)
        point = _interpolated_on_locus(wheel, c_yy, phi_y, phi_z)
        if point is not None:
            growth, omega_d = point
            return [_DB_PER_NEPER * g for g in growth], [w / (2.0 * np.pi) for w in omega_d]
    values = (alpha_rad, speed_m_s, load_n, mu_s, gamma_s_per_m, lateral_offset_m)
    batch = analyse_batch(wheel, contact, *([v] for v in values), method=method, solver=solver)
    return batch.growth_rate_db_s[0].tolist(), batch.frequency_hz[0].tolist()


def _as_points(value) -> np.ndarray:
    """``value`` as a float array of one or more dimensions (itself where it is one already)."""
    if type(value) is np.ndarray and value.ndim and value.dtype is _FLOAT:
        return value
    return np.atleast_1d(np.asarray(value, dtype=float))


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

    ``solver`` for the coupled method: "secular" (:func:`batch_eigenvalues`: the roots
    to ~1e-14, much the fastest for many points), "interpolated" (the same table's roots
    without Newton's polish where the table vouches for them, within 1e-8 (|λ| + 1);
    the fastest, and for one point several times faster than the others) or "dense"
    (stacked eig of the state matrix). With "secular" and "interpolated" each point's
    result is the same bit for bit whatever the batch.
    """
    _check_method(method)
    _check_solver(solver)
    columns = [
        _as_points(a)
        for a in (alpha_rad, speed_m_s, load_n, mu_s, gamma_s_per_m, lateral_offset_m)
    ]
    if len({column.shape for column in columns}) > 1:
        columns = [column.copy() for column in np.broadcast_arrays(*columns)]
    alpha, speed, load, mu, gamma, offset = columns
    lin = _Linearised(contact, alpha, speed, load, mu, gamma)
    if len(wheel.offsets_m) == 1 and np.isfinite(offset).all():
        phi_y, phi_z = wheel.phi_y, wheel.phi_z  # the one row (1, n) serves every point
    else:
        phi_y, phi_z = wheel.amplitudes(offset)  # or its ValueError
    growth, omega_d = _growth_and_frequency(wheel, lin, phi_y, phi_z, method, solver)
    return BatchStability(
        names=wheel.names,
        c_yy=lin.c_yy,
        frequency_hz=omega_d / (2.0 * np.pi),
        growth_rate_db_s=_DB_PER_NEPER * growth,
        speed_m_s=speed,
        load_n=load,
        mu_s=mu,
        gamma_s_per_m=gamma,
        contact=contact,
    )
