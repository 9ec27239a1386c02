"""Wheel modal basis at the contact point (paper, Section 3.2, eq. 2–3).

A mode i has a natural frequency ω_i (rad/s), a structural damping factor η_i (the
viscous modal damping is ξ_i = η_i / 2, eq. 9) and mass-normalised lateral and
vertical amplitudes Φ_yi, Φ_zi (kg^-1/2) at the contact point. The amplitudes may be
tabulated against the lateral offset u_y+ of the contact point and are then
interpolated linearly between table rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["ModalBasis"]


@dataclass(frozen=True)
class ModalBasis:
    """Modal basis of one wheel.

    ``offsets_m`` is the ascending grid of lateral offsets u_y+ (m) at which ``phi_y``
    and ``phi_z`` (shape ``(len(offsets_m), n_modes)``) are given; a single row means
    the amplitudes do not depend on the offset.
    """

    names: tuple[str, ...]
    natural_frequency_hz: np.ndarray
    damping: np.ndarray
    offsets_m: np.ndarray
    phi_y: np.ndarray
    phi_z: np.ndarray

    def __post_init__(self):
        n = len(self.names)
        rows = len(self.offsets_m)
        for field in ("natural_frequency_hz", "damping", "offsets_m", "phi_y", "phi_z"):
            value = np.array(getattr(self, field), dtype=float)
            value.setflags(write=False)
            object.__setattr__(self, field, value)
        if n == 0:
            raise ValueError("a modal basis needs at least one mode")
        if len(set(self.names)) != n:
            raise ValueError(f"mode names must be unique, got {list(self.names)}")
        if self.natural_frequency_hz.shape != (n,) or self.damping.shape != (n,):
            raise ValueError("natural_frequency_hz and damping need one value per mode")
        if self.phi_y.shape != (rows, n) or self.phi_z.shape != (rows, n):
            raise ValueError(f"phi_y and phi_z must have shape ({rows}, {n}) (offsets × modes)")
        if not np.all(np.isfinite(self.phi_y)) or not np.all(np.isfinite(self.phi_z)):
            raise ValueError("modal amplitudes must be finite")
        if not np.all((self.natural_frequency_hz > 0) & np.isfinite(self.natural_frequency_hz)):
            raise ValueError("natural frequencies must be positive and finite (Hz)")
        if not np.all((self.damping >= 0) & (self.damping < 2)):
            raise ValueError("damping factors η must be within [0, 2)")
        if rows > 1 and not np.all(np.diff(self.offsets_m) > 0):
            raise ValueError("lateral offsets must be strictly ascending")

    @property
    def size(self) -> int:
        return len(self.names)

    @cached_property
    def row_keys(self) -> tuple[tuple[bytes, bytes, bytes], ...]:
        """Per table row, (f, η, Φ_y of the row) as bytes: the key of caches of what depends
        on those alone (computed once per basis)."""
        head = (self.natural_frequency_hz.tobytes(), self.damping.tobytes())
        return tuple((*head, row.tobytes()) for row in self.phi_y)

    @cached_property
    def omega(self) -> np.ndarray:
        """Natural circular frequencies ω_i (rad/s)."""
        return 2.0 * np.pi * self.natural_frequency_hz

    @cached_property
    def modal_damping(self) -> np.ndarray:
        """Diagonal of the modal damping matrix 2ΞΩ = η_i ω_i (1/s), eq. (9)."""
        return self.damping * self.omega

    @cached_property
    def damping_matrix(self) -> np.ndarray:
        """2ΞΩ, the modal damping matrix of eq. (9) (1/s)."""
        return np.diag(self.modal_damping)

    @cached_property
    def stiffness_matrix(self) -> np.ndarray:
        """Ω², the modal stiffness matrix of eq. (9) (1/s²)."""
        return np.diag(self.omega**2)

    @cached_property
    def free_state_matrix(self) -> np.ndarray:
        """[[0, I], [−Ω², −2ΞΩ]]: the first-order form of eq. (9) without contact (2n, 2n)."""
        n = self.size
        matrix = np.zeros((2 * n, 2 * n))
        matrix[:n, n:] = np.eye(n)
        matrix[n:, :n] = -self.stiffness_matrix
        matrix[n:, n:] = -self.damping_matrix
        matrix.setflags(write=False)
        return matrix

    @property
    def offset_range_m(self) -> tuple[float, float]:
        """Lateral offsets the tables cover (m); ±inf when amplitudes do not depend on it."""
        if len(self.offsets_m) == 1:
            return (-np.inf, np.inf)
        return (float(self.offsets_m[0]), float(self.offsets_m[-1]))

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise ValueError(
                f"unknown mode {name!r}; the wheel has {', '.join(self.names)}"
            ) from None

    def amplitudes(self, lateral_offset_m=0.0) -> tuple[np.ndarray, np.ndarray]:
        """(Φ_y, Φ_z) at the contact point for offset(s) u_y+ (m), eq. (2)–(3).

        A scalar offset gives two arrays of shape ``(n_modes,)``; an array of P offsets
        gives shape ``(P, n_modes)``. Offsets outside the table raise ValueError.
        """
        if len(self.offsets_m) == 1:
            if isinstance(lateral_offset_m, (float, int)) or np.ndim(lateral_offset_m) == 0:
                if not math.isfinite(lateral_offset_m):
                    raise ValueError(f"lateral offset {lateral_offset_m!r} m must be finite")
                return self.phi_y[0], self.phi_z[0]
            offsets = np.asarray(lateral_offset_m, dtype=float)
            if not np.isfinite(offsets).all():
                raise ValueError("lateral offsets must be finite (m)")
            shape = offsets.shape + (self.size,)  # the one row for every offset
            return (
                self.phi_y.repeat(offsets.size, axis=0).reshape(shape),
                self.phi_z.repeat(offsets.size, axis=0).reshape(shape),
            )
        low, high = self.offset_range_m
        offsets = np.asarray(lateral_offset_m, dtype=float)
        if not (
            np.isfinite(offsets).all()
            and offsets.min(initial=low) >= low
            and offsets.max(initial=high) <= high
        ):
            raise ValueError(f"lateral offset must be within [{low}, {high}] m for this wheel")
        flat = offsets.reshape(-1)
        upper = np.clip(
            np.searchsorted(self.offsets_m, flat, side="right"), 1, len(self.offsets_m) - 1
        )
        lower = upper - 1
        weight = (
            (flat - self.offsets_m[lower]) / (self.offsets_m[upper] - self.offsets_m[lower])
        )[:, None]
        phi_y = (1 - weight) * self.phi_y[lower] + weight * self.phi_y[upper]
        phi_z = (1 - weight) * self.phi_z[lower] + weight * self.phi_z[upper]
        shape = offsets.shape + (self.size,)
        return phi_y.reshape(shape), phi_z.reshape(shape)
