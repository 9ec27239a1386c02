"""The paper's reference configuration (Table 1, central column) and parameter ranges.

These constants are the one source of the physical defaults: the parameter
declarations (:mod:`squeal_ros.parameters`), the CLI and the tests take them from here.
SI units: rad, m/s, N, s/m, m.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["OperatingPoint", "REFERENCE", "TABLE1_RANGES", "KMH"]

KMH = 1.0 / 3.6  # m/s per km/h


@dataclass(frozen=True)
class OperatingPoint:
    """Kinetic and friction parameters of one wheel at one instant (SI units)."""

    alpha_rad: float = 0.020  # angle of attack α
    speed_m_s: float = 20.0 * KMH  # rolling speed V_x
    load_n: float = 45e3  # static wheel load N
    mu_s: float = 0.4  # friction coefficient at zero sliding velocity, eq. (7)
    gamma_s_per_m: float = -0.1  # friction slope γ ≤ 0, eq. (7)
    lateral_offset_m: float = 0.0  # lateral offset u_y+ of the contact point

    @property
    def sliding_velocity_m_s(self) -> float:
        """V_y ≈ α V_x (m/s)."""
        return self.alpha_rad * self.speed_m_s


REFERENCE = OperatingPoint()

# Table 1: (minimum, reference, maximum), SI units.
TABLE1_RANGES = {
    "alpha_rad": (0.015, 0.020, 0.025),
    "speed_m_s": (10.0 * KMH, 20.0 * KMH, 40.0 * KMH),
    "lateral_offset_m": (-0.02, 0.0, 0.02),
    "load_n": (25e3, 45e3, 62.5e3),
    "mu_s": (0.3, 0.4, 0.5),
    "gamma_s_per_m": (-0.05, -0.1, -0.5),
}
