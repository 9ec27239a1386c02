"""A wheel's modal basis at the contact point from its cross-section (axisymmetric FE).

Axes: the profile's (r, z) are radius and axial position. At the contact point (θ = 0, the
bottom of the wheel, where cos nθ = 1) the paper's lateral axis y is the profile's z and
its vertical axis z points up, away from the rail (eq. 4: u_z > 0 unloads the contact), so

    Φ_y = U_z(contact),   Φ_z = −U_r(contact)

in kg^-1/2 for the mass-normalised shapes of :mod:`.axisymmetric`. Each harmonic n ≥ 1
has two twins, cos nθ and sin nθ; only the cos nθ twin, with its antinode at the contact,
has Φ_y, Φ_z ≠ 0 there (the sin nθ twin has a node), so it is the one listed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .axisymmetric import STEEL, AxisymmetricSection, Material, harmonic_weight
from .mesh import insert_boundary_points, triangulate
from .profile import Profile, ProfileError

__all__ = [
    "WheelMode",
    "WheelModes",
    "compute_wheel_modes",
    "KINDS",
    "NODAL_THRESHOLD",
    "paper_damping",
]

KINDS = ("radial", "circumferential", "axial")
"""Mode families by the displacement component (u_r, u_θ, u_z) with the largest kinetic energy."""

NODAL_THRESHOLD = 0.1
"""Nodal circles are sign changes of the radial profile of the dominant component where it
exceeds this fraction of its largest magnitude (smaller wiggles near nodes are ignored)."""

_RADIAL_BINS = 48


@dataclass(frozen=True)
class WheelMode:
    """One mode: harmonic n, family, nodal circles m, frequency and contact amplitudes.

    ``phi_y`` and ``phi_z`` have one value per lateral offset (kg^-1/2); ``kinetic_share``
    is the share of kinetic energy in (u_r, u_θ, u_z).
    """

    name: str
    harmonic: int
    kind: str
    nodal_circles: int
    natural_frequency_hz: float
    phi_y: np.ndarray
    phi_z: np.ndarray
    kinetic_share: np.ndarray


@dataclass(frozen=True)
class WheelModes:
    """Every mode of a wheel up to the cut-off, with what made it."""

    profile: Profile
    material: Material
    bore: str
    mesh_size_m: float
    points: np.ndarray  # (2, N) mesh vertices (r, z), m
    triangles: np.ndarray  # (3, T)
    dof_count: int
    harmonics: tuple[int, ...]
    max_frequency_hz: float
    contact_m: tuple[float, float]  # (r, z) of the nominal contact point
    lateral_offsets_m: np.ndarray
    mass_kg: float
    modes: list[WheelMode]
    shapes: list[np.ndarray] = field(repr=False)  # per mode: (3, N) U_r, U_θ, U_z at the vertices


def paper_damping(mode: WheelMode, bore: str) -> float:
    """The paper's structural damping factors (Section 4.1): 1 % for n = 0, 1 on the axle, else
    0.01 %."""
    return 1.0e-2 if bore == "clamped" and mode.harmonic <= 1 else 1.0e-4


def _nodal_circles(values: np.ndarray, radius: np.ndarray) -> int:
    """Sign changes along r of the bin-averaged nodal values, ignoring the small ones."""
    edges = np.linspace(radius.min(), radius.max(), _RADIAL_BINS + 1)
    bins = np.clip(np.searchsorted(edges, radius, side="right") - 1, 0, _RADIAL_BINS - 1)
    sums = np.bincount(bins, weights=values, minlength=_RADIAL_BINS)
    counts = np.bincount(bins, minlength=_RADIAL_BINS)
    profile = sums[counts > 0] / counts[counts > 0]
    significant = profile[np.abs(profile) > NODAL_THRESHOLD * np.abs(profile).max()]
    return int(np.count_nonzero(np.diff(np.sign(significant))))


def _names(modes: list[tuple]) -> list[str]:
    """mLn for axial modes, Rn / Cn (mRn / mCn with nodal circles) otherwise; repeats get _2,
    _3."""
    names, seen = [], {}
    for kind, m, n in modes:
        letter = {"axial": "L", "radial": "R", "circumferential": "C"}[kind]
        base = f"{m}L{n}" if kind == "axial" else (f"{letter}{n}" if m == 0 else f"{m}{letter}{n}")
        seen[base] = seen.get(base, 0) + 1
        names.append(base if seen[base] == 1 else f"{base}_{seen[base]}")
    return names


def compute_wheel_modes(
    profile: Profile,
    material: Material = STEEL,
    bore: str = "clamped",
    max_frequency_hz: float = 6000.0,
    harmonics: int | None = None,
    contact_z_m: float | None = None,
    lateral_offsets_m=(0.0,),
    mesh_size_m: float = 0.005,
) -> WheelModes:
    """Modes of the wheel of revolution of ``profile`` up to ``max_frequency_hz``.

    ``bore``: "clamped" fixes the bore (the edges at the smallest radius: pressed on the
    axle), "free" leaves it free (rigid-body motions are dropped). ``harmonics``: n = 0…N;
    None solves n = 0, 1, … until a harmonic has no mode below the cut-off. The contact
    lies on the tread at ``contact_z_m`` (None: :meth:`Profile.nominal_contact_z`) and the
    amplitudes are read there shifted by each lateral offset (m, along z), sorted ascending.
    """
    if bore not in ("clamped", "free"):
        raise ValueError(f"bore {bore!r} must be 'clamped' or 'free'")
    if not max_frequency_hz > 1.0:
        raise ValueError(f"max frequency {max_frequency_hz!r} Hz must be above 1 Hz")
    if not mesh_size_m > 0:
        raise ValueError(f"mesh size {mesh_size_m!r} m must be positive")
    if harmonics is not None and not 0 <= harmonics <= 100:
        raise ValueError(f"harmonics {harmonics!r} must be within [0, 100]")
    offsets = np.sort(np.asarray(lateral_offsets_m, dtype=float).ravel())
    if offsets.size == 0 or np.any(np.diff(offsets) <= 0) or not np.isfinite(offsets).all():
        raise ValueError("lateral offsets must be distinct finite values (m)")
    contact_z = profile.nominal_contact_z() if contact_z_m is None else float(contact_z_m)
    contact = (profile.tread_radius(contact_z), contact_z)
    reads = []
    for offset in offsets:
        try:
            reads.append((profile.tread_radius(contact_z + offset), contact_z + offset))
        except ProfileError as error:
            raise ProfileError(
                f"lateral offset {offset:g} m from the contact at z = {contact_z:g} m: {error}"
            ) from None
    meshed = insert_boundary_points(profile, reads + [contact])
    at_bore = meshed.r_m <= meshed.r_m.min() + 1e-9
    if bore == "clamped" and not np.any(at_bore & np.roll(at_bore, -1)):
        raise ProfileError(
            "--bore clamped needs the bore as an edge at the section's smallest radius"
            " (two points at that r)"
        )
    points, triangles = triangulate(meshed, mesh_size_m)
    read_vertices = [int(np.argmin(np.hypot(points[0] - r, points[1] - z))) for r, z in reads]
    clamped = (
        np.isclose(points[0], meshed.r_m.min(), rtol=0, atol=1e-9) if bore == "clamped" else None
    )
    section = AxisymmetricSection(points, triangles, material, clamped=clamped)
    mass = (
        harmonic_weight(0)
        * material.density_kg_m3
        * float(section.mesh.p[0][section.mesh.t].mean(axis=0) @ _areas(section.mesh))
    )

    found, shapes, solved = [], [], []
    for n in range(101 if harmonics is None else harmonics + 1):
        frequencies, vectors = section.modes(n, max_frequency_hz)
        solved.append(n)
        if harmonics is None and len(frequencies) == 0 and n > 1:
            break
        nodal = np.stack(
            [section.component_at_vertices(vectors, c) for c in range(3)]
        )  # (3, N, k)
        shares = section.kinetic_fractions(vectors)
        for k, frequency in enumerate(frequencies):
            kind_index = int(np.argmax(shares[:, k]))
            shape = nodal[:, :, k]
            phi_y, phi_z = shape[2, read_vertices], -shape[0, read_vertices]
            centre = int(np.argmin(np.abs(offsets)))
            dominant = phi_y[centre] if abs(phi_y[centre]) >= abs(phi_z[centre]) else phi_z[centre]
            sign = -1.0 if dominant < 0 else 1.0
            found.append(
                (
                    KINDS[kind_index],
                    _nodal_circles(shape[kind_index], points[0]),
                    n,
                    float(frequency),
                    sign * phi_y,
                    sign * phi_z,
                    shares[:, k],
                )
            )
            shapes.append(sign * shape)
    order = sorted(range(len(found)), key=lambda i: found[i][3])
    found = [found[i] for i in order]
    shapes = [shapes[i] for i in order]
    names = _names([(kind, m, n) for kind, m, n, *_ in found])
    modes = [
        WheelMode(name, n, kind, m, f, np.asarray(py), np.asarray(pz), np.asarray(share))
        for name, (kind, m, n, f, py, pz, share) in zip(names, found)
    ]
    if not modes:
        raise ProfileError(f"the wheel has no mode below {max_frequency_hz} Hz")
    return WheelModes(
        profile=meshed,
        material=material,
        bore=bore,
        mesh_size_m=mesh_size_m,
        points=points,
        triangles=triangles,
        dof_count=section.dof_count,
        harmonics=tuple(solved),
        max_frequency_hz=max_frequency_hz,
        contact_m=contact,
        lateral_offsets_m=offsets,
        mass_kg=mass,
        modes=modes,
        shapes=shapes,
    )


def _areas(mesh) -> np.ndarray:
    p, t = mesh.p, mesh.t
    a, b, c = p[:, t[0]], p[:, t[1]], p[:, t[2]]
    return 0.5 * np.abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
