"""A wheel's cross-section: the closed polygon (r, z) of the half-plane r ≥ 0,
and its contact points.

r is the distance from the axle centre line and z the axial coordinate, both in m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Profile", "ProfileError", "NOMINAL_ROLLING_LINE_M", "FLANGE_ZONE_M"]

NOMINAL_ROLLING_LINE_M = 0.07
"""Distance of the nominal rolling line from the rim's inner (flange-side) face (m): the
paper's contact point for u_y+ = 0 (Section 4.1), as for UIC wheels."""

FLANGE_ZONE_M = 0.05
"""Radial depth below the flange tip within which the rim's flange-side face is sought (m)."""


class ProfileError(ValueError):
    """A cross-section that cannot be meshed (one line naming what is wrong)."""


def _segments_cross(p1, p2, q1, q2) -> bool:
    """Whether segments p1p2 and q1q2 cross properly (not at shared end points)."""

    def orientation(a, b, c):
        return np.sign((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))

    d1, d2 = orientation(q1, q2, p1), orientation(q1, q2, p2)
    d3, d4 = orientation(p1, p2, q1), orientation(p1, p2, q2)
    return d1 * d2 < 0 and d3 * d4 < 0


@dataclass(frozen=True)
class Profile:
    """A validated cross-section polygon, counter-clockwise in (r, z),
    without the closing point."""

    r_m: np.ndarray
    z_m: np.ndarray

    @classmethod
    def from_points(cls, r_m, z_m, where: str = "profile") -> Profile:
        """Validate a polygon given as one closed ring of points (last = first, or implied).

        Needs at least 3 distinct points, finite, r > 0 (an annulus: the wheel has a bore),
        no repeated consecutive points and no self-intersection. Raises ProfileError.
        """
        r = np.asarray(r_m, dtype=float).ravel()
        z = np.asarray(z_m, dtype=float).ravel()
        if r.shape != z.shape:
            raise ProfileError(f"{where}: r_m and z_m need the same number of points")
        if not (np.isfinite(r).all() and np.isfinite(z).all()):
            raise ProfileError(f"{where}: every r_m and z_m must be a finite number (m)")
        if len(r) >= 2 and r[0] == r[-1] and z[0] == z[-1]:
            r, z = r[:-1], z[:-1]
        if len(r) < 3:
            raise ProfileError(
                f"{where}: needs at least 3 distinct points of a closed polygon, got {len(r)}"
            )
        if r.min() <= 0:
            raise ProfileError(
                f"{where}: every r_m must be > 0 "
                f"(the section lies off the axle centre line, with a bore), got {r.min()!r}"
            )
        step = np.hypot(np.roll(r, -1) - r, np.roll(z, -1) - z)
        if step.min() <= 1e-9 * max(np.ptp(r), np.ptp(z)):
            raise ProfileError(f"{where}: point {int(step.argmin()) + 1} repeats its neighbour")
        area = 0.5 * np.sum(r * np.roll(z, -1) - np.roll(r, -1) * z)
        if area == 0:
            raise ProfileError(f"{where}: the polygon encloses no area")
        if area < 0:
            r, z = r[::-1].copy(), z[::-1].copy()
        points = np.column_stack([r, z])
        n = len(points)
        for i in range(n):
            for j in range(i + 2, n):
                if i == 0 and j == n - 1:
                    continue
                if _segments_cross(points[i], points[(i + 1) % n], points[j], points[(j + 1) % n]):
                    raise ProfileError(
                        f"{where}: not a simple polygon: edge {i + 1} crosses edge {j + 1}"
                    )
        return cls(r, z)

    @property
    def points(self) -> np.ndarray:
        return np.column_stack([self.r_m, self.z_m])

    def mirrored(self) -> Profile:
        """The section mirrored in z (z → −z)."""
        return Profile.from_points(self.r_m, -self.z_m)

    def tread_radius(self, z_m: float) -> float:
        """Outermost radius of the section at axial position z (m): the tread there."""
        r, z = self.r_m, self.z_m
        r2, z2 = np.roll(r, -1), np.roll(z, -1)
        low, high = np.minimum(z, z2), np.maximum(z, z2)
        hits = (low <= z_m) & (z_m <= high) & (high > low)
        if not hits.any():
            raise ProfileError(
                f"contact z = {z_m:g} m lies outside the section's z range "
                f"[{z.min():g}, {z.max():g}] m"
            )
        t = (z_m - z[hits]) / (z2[hits] - z[hits])
        return float(np.max(r[hits] + t * (r2[hits] - r[hits])))

    def nominal_contact_z(self) -> float:
        """The nominal rolling line: 70 mm from the rim's flange-side face, towards the field side.

        The flange tip is the section's largest radius; the flange-side face is the extreme z,
        on the flange tip's side of the rim, of the points within 50 mm below the tip.
        """
        r, z = self.r_m, self.z_m
        tip = int(np.argmax(r))
        rim = r >= r[tip] - FLANGE_ZONE_M
        rim_centre = 0.5 * (z[rim].min() + z[rim].max())
        side = -1.0 if z[tip] < rim_centre else 1.0
        face = z[rim].min() if side < 0 else z[rim].max()
        contact = face - side * NOMINAL_ROLLING_LINE_M
        if not (z[rim].min() < contact < z[rim].max()):
            raise ProfileError(
                f"the nominal rolling line ({NOMINAL_ROLLING_LINE_M} m from the rim face "
                f"at z = {face} m) lies off the rim: give --contact-z"
            )
        return float(contact)
