"""What ``squeal-ros wheel-modes`` writes: wheel-file entries, their header, the JSON summary."""

from __future__ import annotations

from .modes import WheelModes, paper_damping

__all__ = [
    "assign_damping",
    "wheel_file_modes",
    "wheel_file_header",
    "modes_json",
    "NO_CONTACT_AMPLITUDE",
]

NO_CONTACT_AMPLITUDE = 1e-6
"""Modes whose |Φ_y|, |Φ_z| stay below this at every offset (kg^-1/2: torsion, u_θ alone) are
left out of the wheel file: they do not couple to the contact forces (eq. 9)."""


def assign_damping(result: WheelModes, damping=None, per_mode=None) -> list[float]:
    """η of each mode: ``per_mode[name]``, else ``per_mode['default']``, else ``damping``, else the
    paper's."""
    per_mode = per_mode or {}
    unknown = sorted(set(per_mode) - {m.name for m in result.modes} - {"default"})
    if unknown:
        raise ValueError(
            f"damping file: no mode {unknown[0]!r} "
            f"(the wheel has {', '.join(m.name for m in result.modes)})"
        )
    values = []
    for mode in result.modes:
        eta = per_mode.get(mode.name, per_mode.get("default", damping))
        eta = paper_damping(mode, result.bore) if eta is None else eta
        if isinstance(eta, bool) or not isinstance(eta, (int, float)) or not (0 <= eta < 2):
            raise ValueError(
                f"damping of mode {mode.name} = {eta!r} must be a fraction within [0, 2)"
            )
        values.append(float(eta))
    return values


def _mode_comment(mode) -> str:
    share = {"radial": 0, "circumferential": 1, "axial": 2}[mode.kind]
    return (
        f"n = {mode.harmonic}, {mode.kind}, {mode.nodal_circles} nodal circle(s), "
        f"{100 * mode.kinetic_share[share]:.0f} % of kinetic energy in u_{'rtz'[share]}"
    )


def wheel_file_modes(result: WheelModes, damping: list[float]) -> list[dict]:
    """Entries for :func:`squeal_ros.wheel_file.format_wheel`, in ascending frequency."""
    return [
        {
            "name": mode.name,
            "natural_frequency_hz": mode.natural_frequency_hz,
            "damping": eta,
            "phi_y": list(mode.phi_y),
            "phi_z": list(mode.phi_z),
            "comment": _mode_comment(mode),
        }
        for mode, eta in zip(result.modes, damping)
        if max(abs(mode.phi_y).max(), abs(mode.phi_z).max()) > NO_CONTACT_AMPLITUDE
    ]


def wheel_file_header(result: WheelModes, profile_name: str, solver: str) -> str:
    """The comment block saying how the file was made."""
    material = result.material
    r, z = result.contact_m
    return "\n".join(
        [
            f"Made by squeal-ros wheel-modes from the cross-section {profile_name}:",
            "  axisymmetric finite elements (scikit-fem, P2 triangles; "
            f"gmsh mesh, size {result.mesh_size_m} m,",
            f"  {result.triangles.shape[1]} triangles, {result.dof_count} degrees of freedom "
            "per harmonic),",
            f"  Fourier harmonics n = {result.harmonics[0]}..{result.harmonics[-1]}, "
            f"every mode up to {result.max_frequency_hz:g} Hz ({solver}).",
            f"Material: E = {material.young_modulus_pa:g} Pa, nu = {material.poisson_ratio:g}, "
            f"rho = {material.density_kg_m3:g} kg/m^3;"
            f" wheel mass {result.mass_kg:.1f} kg; bore {result.bore}.",
            "Mass-normalised over the whole 3-D wheel, SI units (kg^-1/2): Phi^T M Phi = 1 "
            "with M including",
            "  the integral of cos^2(n theta) over the circumference "
            "(2 pi for n = 0, pi for n >= 1).",
            f"Contact point on the tread at r = {r:.5f} m, z = {z:.5f} m (theta = 0); "
            "amplitudes read there and at",
            "  each lateral offset along z (lateral_offsets_m, the tread radius at each):",
            "  phi_y = U_z (axle direction = the profile's z), phi_z = -U_r "
            "(vertical, up = away from the rail).",
            "For n >= 1 each mode has a cos(n theta) and a sin(n theta) twin "
            "at the same frequency; the one listed",
            "  is the cos(n theta) twin, whose antinode lies at the contact: "
            "the sin twin has a node there and does",
            "  not couple. Torsional modes (|phi| < 1e-6 at the contact) are left out.",
            "Names: the displacement component with the largest kinetic energy gives L (axial), "
            "R (radial) or C",
            "  (circumferential); m in mLn counts nodal circles "
            "as sign changes along r of that component.",
            "Damping eta: the paper's choice "
            "(1 % for n = 0, 1 on the axle, 0.01 % otherwise) unless given.",
        ]
    )


def modes_json(result: WheelModes, damping: list[float]) -> dict:
    """The modes as one JSON-ready object (SI units)."""
    r, z = result.contact_m
    return {
        "mass_kg": result.mass_kg,
        "bore": result.bore,
        "contact_r_m": r,
        "contact_z_m": z,
        "lateral_offsets_m": [float(v) for v in result.lateral_offsets_m],
        "harmonics": list(result.harmonics),
        "dof_count": int(result.dof_count),
        "modes": [
            {
                "name": mode.name,
                "harmonic": mode.harmonic,
                "kind": mode.kind,
                "nodal_circles": mode.nodal_circles,
                "natural_frequency_hz": mode.natural_frequency_hz,
                "damping": eta,
                "phi_y": [float(v) for v in mode.phi_y],
                "phi_z": [float(v) for v in mode.phi_z],
                "kinetic_share_r_theta_z": [round(float(v), 4) for v in mode.kinetic_share],
            }
            for mode, eta in zip(result.modes, damping)
        ],
    }
