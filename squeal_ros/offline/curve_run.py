"""Kinematics of a synthetic curve run: track layout, speed profile, angle of attack and load.

The layout is straight → transition (clothoid) → circular curve of radius R →
transition → straight. The leading axle of a rigid bogie with wheelbase 2b takes the
chordal angle b/R plus the yaw its lateral play σ allows, α = b/R + σ/(2b), both scaled
by the local curvature; the outer wheel's load grows with the unbalanced lateral
acceleration (cant deficiency): N = N₀ (1 + a_u h_cg / (g b₀)), a_u = V²/R − g h_t/s.
SI units throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["CurveRun", "RunProfile"]

GRAVITY = 9.81  # m/s²


@dataclass(frozen=True)
class CurveRun:
    """A curve run: layout, vehicle and speed profile (SI units)."""

    radius_m: float = 80.0
    curve_length_m: float = 60.0
    transition_length_m: float = 20.0
    straight_length_m: float = 30.0  # before and after the curve
    curve_speed_m_s: float = 20.0 / 3.6
    straight_speed_m_s: float = 30.0 / 3.6
    half_wheelbase_m: float = 1.0  # b: bogie wheelbase 2b = 2.0 m
    lateral_play_m: float = 0.005  # σ: flangeway clearance used by the bogie yaw
    static_load_n: float = 45e3  # N₀ per wheel
    cant_m: float = 0.05  # h_t
    gauge_m: float = 1.5  # s: distance between the contact points
    centre_of_gravity_m: float = 1.2  # h_cg above the rail

    def __post_init__(self):
        for name in (
            "radius_m",
            "curve_length_m",
            "curve_speed_m_s",
            "straight_speed_m_s",
            "half_wheelbase_m",
            "static_load_n",
            "gauge_m",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value!r} must be positive and finite")
        for name in (
            "transition_length_m",
            "straight_length_m",
            "lateral_play_m",
            "cant_m",
            "centre_of_gravity_m",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} = {value!r} must be non-negative and finite")

    @property
    def length_m(self) -> float:
        return 2 * (self.straight_length_m + self.transition_length_m) + self.curve_length_m

    def curvature_fraction(self, position_m):
        """Local curvature over 1/R (0 on straights, 1 in the circular curve, linear in
        transitions)."""
        s = np.asarray(position_m, dtype=float)
        entry = self.straight_length_m
        body = entry + self.transition_length_m
        exit_ = body + self.curve_length_m
        end = exit_ + self.transition_length_m
        ramp = max(self.transition_length_m, 1e-9)
        rising = np.clip((s - entry) / ramp, 0.0, 1.0)
        falling = np.clip((end - s) / ramp, 0.0, 1.0)
        return np.minimum(rising, falling)

    def speed(self, position_m):
        """Speed profile (m/s): straight speed, braking/accelerating linearly over the
        transitions."""
        fraction = self.curvature_fraction(position_m)
        return (
            self.straight_speed_m_s + (self.curve_speed_m_s - self.straight_speed_m_s) * fraction
        )

    def profile(self, rate_hz: float) -> RunProfile:
        """Noise-free time histories sampled at ``rate_hz``, integrating position from the speed
        profile."""
        step = 1.0 / rate_hz
        positions, times = [0.0], [0.0]
        while positions[-1] < self.length_m:
            positions.append(positions[-1] + float(self.speed(positions[-1])) * step)
            times.append(times[-1] + step)
        s = np.array(positions)
        fraction = self.curvature_fraction(s)
        speed = self.speed(s)
        alpha = fraction * (
            self.half_wheelbase_m / self.radius_m
            + self.lateral_play_m / (2 * self.half_wheelbase_m)
        )
        unbalanced = fraction * (speed**2 / self.radius_m - GRAVITY * self.cant_m / self.gauge_m)
        load = self.static_load_n * (
            1 + unbalanced * self.centre_of_gravity_m / (GRAVITY * self.gauge_m / 2)
        )
        return RunProfile(np.array(times), s, speed, alpha, load)


@dataclass(frozen=True)
class RunProfile:
    """Time histories of one run: time (s), position (m), speed (m/s), angle of attack (rad), load
    (N)."""

    time_s: np.ndarray
    position_m: np.ndarray
    speed_m_s: np.ndarray
    alpha_rad: np.ndarray
    load_n: np.ndarray
