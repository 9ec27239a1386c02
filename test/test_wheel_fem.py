"""Wheel modes by axisymmetric finite elements (squeal_ros.wheel_fem) against closed forms,
a 3-D tetrahedral model of the same body, mesh halving and mirror symmetry."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import special
from scipy.integrate import quad
from scipy.optimize import brentq

pytest.importorskip("skfem")
pytest.importorskip("gmsh")

from squeal_ros.wheel_fem import STEEL, Profile, ProfileError, compute_wheel_modes  # noqa: E402
from squeal_ros.wheel_fem.axisymmetric import AxisymmetricSection  # noqa: E402
from squeal_ros.wheel_fem.mesh import revolve_tetrahedra, triangulate  # noqa: E402

E, NU, RHO = STEEL.young_modulus_pa, STEEL.poisson_ratio, STEEL.density_kg_m3


def rectangle(r0, r1, z0, z1):
    return Profile.from_points([r0, r1, r1, r0], [z0, z0, z1, z1])


# A small wheel-like section: hub, web (30 mm), rim offset to one side (so that Φ_z ≠ 0)
WHEEL_LIKE = Profile.from_points(
    [0.04, 0.06, 0.06, 0.10, 0.10, 0.12, 0.12, 0.10, 0.10, 0.06, 0.06, 0.04],
    [-0.03, -0.03, -0.015, -0.015, -0.03, -0.03, 0.04, 0.04, 0.015, 0.015, 0.03, 0.03],
)
WHEEL_LIKE_CONTACT_Z = 0.025


def axial_modes(section, n, max_hz):
    """Frequencies and shapes of the modes of harmonic n whose kinetic energy is mostly axial."""
    frequencies, shapes = section.modes(n, max_hz)
    axial = section.kinetic_fractions(shapes)[2] > 0.5
    return frequencies[axial], shapes[:, axial]


# --- Annular plate, clamped at the inner edge r = b, free at r = a: Kirchhoff theory ------------
# Leissa, Vibration of Plates (NASA SP-160, 1969), Chapter 2 (annular plates): the deflection
# W(r) cos nθ = [A J_n(kr) + B Y_n(kr) + C I_n(kr) + D K_n(kr)] cos nθ with k⁴ = ρhω²/D, and the
# frequency equation is the determinant of W = W' = 0 at r = b and M_r = V_r = 0 at r = a:
#   M_r ∝ W'' + ν (W'/r − n² W/r²),  V_r ∝ (∇²W)' − (1 − ν) n² (r W' − W)/r³.
# Solved here numerically (roots of the determinant), mode normalised over the 3-D plate:
# c_n ρ h ∫ W² r dr = 1 (c_n = 2π for n = 0, π otherwise).


def _bessel(n, x, order):
    return np.array(
        [
            special.jvp(n, x, order),
            special.yvp(n, x, order),
            special.ivp(n, x, order),
            special.kvp(n, x, order),
        ]
    )


def _plate_conditions(n, k, b, a):
    def derivative(r, order):
        return k**order * _bessel(n, k * r, order)

    w, w1, w2, w3 = (derivative(a, order) for order in range(4))
    moment = w2 + NU * (w1 / a - n * n * w / a**2)
    laplacian_slope = w3 + w2 / a - w1 / a**2 - n * n * (w1 / a**2 - 2 * w / a**3)
    shear = laplacian_slope - (1 - NU) * n * n * (w1 * a - w) / a**3
    rows = np.array([derivative(b, 0), derivative(b, 1), moment, shear])
    return rows / np.linalg.norm(rows, axis=1, keepdims=True)


def kirchhoff_annulus(n, b, a, h, count):
    """The first ``count`` (frequency Hz, mass-normalised |W(a)| kg^-1/2) of harmonic n."""
    rigidity = E * h**3 / (12 * (1 - NU**2))
    grid = np.linspace(0.5 / a, 16 / a, 300)  # k a: the first two roots of n ≤ 3 lie below 16
    values = [np.linalg.det(_plate_conditions(n, k, b, a)) for k in grid]
    found = []
    for low, high, v_low, v_high in zip(grid, grid[1:], values, values[1:]):
        if np.sign(v_low) == np.sign(v_high):
            continue
        k = brentq(lambda x: np.linalg.det(_plate_conditions(n, x, b, a)), low, high, xtol=1e-14)
        coefficients = np.linalg.svd(_plate_conditions(n, k, b, a))[2][-1]
        # shape and the lambdas using it are called only within this iteration (B023 is moot)
        shape = lambda r: coefficients @ _bessel(n, k * r, 0)  # noqa: E731, B023
        mass = (
            (2 * math.pi if n == 0 else math.pi)
            * RHO
            * h
            * quad(lambda r: shape(r) ** 2 * r, b, a, limit=200)[0]  # noqa: B023
        )
        found.append(
            (
                k * k * math.sqrt(rigidity / (RHO * h)) / (2 * math.pi),
                abs(shape(a)) / math.sqrt(mass),
            )
        )
        if len(found) == count:
            break
    return found


@pytest.fixture(scope="module")
def annular_plate():
    b, a, h = 0.1, 0.4, 0.01  # thickness / span = 1/30
    points, triangles = triangulate(rectangle(b, a, -h / 2, h / 2), 0.004)
    return b, a, h, AxisymmetricSection(points, triangles, STEEL, clamped=np.isclose(points[0], b))


@pytest.mark.parametrize("n", [0, 1, 2, 3])
def test_annular_plate_matches_kirchhoff(annular_plate, n):
    """Fundamental of each n within 0.6 % and its edge amplitude within 1 %; the second mode
    0–1.5 % below Kirchhoff, as shear deformation and rotary inertia (Mindlin) predict."""
    b, a, h, section = annular_plate
    (f1, w1), (f2, _) = kirchhoff_annulus(n, b, a, h, 2)
    frequencies, shapes = axial_modes(section, n, 1.2 * f2)
    assert frequencies[0] == pytest.approx(f1, rel=6e-3)
    edge = abs(section.component_at(shapes[:, :1], 2, [[a - 1e-9], [0.0]])[0, 0])
    assert edge == pytest.approx(w1, rel=1e-2)
    assert 0 < 1 - frequencies[1] / f2 < 0.015


# --- Thin ring of square section (radius R, side t), free ------------------------------------
# Love / Hoppe ring theory (e.g. Blevins, Formulas for Natural Frequency and Mode Shape, the
# ring tables): in-plane inextensional bending ω² = EI/(ρAR⁴) n²(n² − 1)²/(n² + 1) with
# u_θ = −u_r/n, so a mass-normalised radial amplitude 1/√(πρAR(1 + 1/n²)); out-of-plane
# ω² = EI/(ρAR⁴) n²(n² − 1)²/(n² + EI/GJ) with amplitude 1/√(πρAR); J = 0.1406 t⁴.


@pytest.fixture(scope="module")
def thin_ring():
    radius, side = 0.3, 0.015  # R/t = 20
    points, triangles = triangulate(
        rectangle(radius - side / 2, radius + side / 2, -side / 2, side / 2), 0.004
    )
    return radius, side, AxisymmetricSection(points, triangles, STEEL)


@pytest.mark.parametrize("n", [2, 3])
def test_thin_ring_matches_ring_theory(thin_ring, n):
    """In-plane and out-of-plane ring modes within 0.5 % (thin-ring theory neglects shear and
    rotary inertia, O((n t/R)²)); centroid amplitudes within 0.5 %."""
    radius, side, section = thin_ring
    area, inertia = side**2, side**4 / 12
    shear_modulus = E / (2 * (1 + NU))
    scale = E * inertia / (RHO * area * radius**4)
    in_plane = math.sqrt(scale * n * n * (n * n - 1) ** 2 / (n * n + 1)) / (2 * math.pi)
    out_of_plane = math.sqrt(
        scale
        * n
        * n
        * (n * n - 1) ** 2
        / (n * n + E * inertia / (shear_modulus * 0.1406 * side**4))
    ) / (2 * math.pi)
    frequencies, shapes = section.modes(n, 1.1 * max(in_plane, out_of_plane))
    assert (
        len(frequencies) == 2
    )  # nothing else below: the rigid motions of n = 0, 1 are not in n ≥ 2
    radial_first = section.kinetic_fractions(shapes)[0] > 0.5
    out_index, in_index = int(np.argmax(~radial_first)), int(np.argmax(radial_first))
    assert frequencies[in_index] == pytest.approx(in_plane, rel=5e-3)
    assert frequencies[out_index] == pytest.approx(out_of_plane, rel=5e-3)
    centroid = [[radius], [0.0]]
    assert abs(section.component_at(shapes, 0, centroid)[0, in_index]) == pytest.approx(
        1 / math.sqrt(math.pi * RHO * area * radius * (1 + 1 / n**2)), rel=5e-3
    )
    assert abs(section.component_at(shapes, 2, centroid)[0, out_index]) == pytest.approx(
        1 / math.sqrt(math.pi * RHO * area * radius), rel=5e-3
    )


def test_free_ring_drops_rigid_motions_and_has_the_ring_n0_modes(thin_ring):
    """A free ring's rigid-body motions (n = 0: axial translation, spin; n = 1: translation and
    tilt) are at 0 Hz and are left out; what remains of n = 0 below 3 kHz is the ring's twist
    ("rolling") mode and its breathing mode, f = √(E/ρ)/(2πR) × (1/√2 for a square section's
    twist, 1), within 0.1 %."""
    radius, _, section = thin_ring
    frequencies, _ = section.modes(0, 3000.0)
    ring = math.sqrt(E / RHO) / (2 * math.pi * radius)
    np.testing.assert_allclose(frequencies, [ring / math.sqrt(2), ring], rtol=1e-3)
    assert section.modes(1, 3000.0)[0].min() > 1000


# --- The same body as a 3-D tetrahedral model ---------------------------------------------------


@pytest.fixture(scope="module")
def wheel_like_modes():
    return compute_wheel_modes(
        WHEEL_LIKE,
        max_frequency_hz=7500,
        harmonics=3,
        contact_z_m=WHEEL_LIKE_CONTACT_Z,
        mesh_size_m=0.004,
    )


def test_three_d_tetrahedral_model_agrees(wheel_like_modes):
    """The ten lowest modes of a 3-D model (P2 tetrahedra, scikit-fem, bore clamped) are the
    axisymmetric ones in the same order, once for n = 0 and as a cos/sin pair for n ≥ 1. The
    coarse 3-D mesh (20 mm, 1.5 elements across the web) is stiffer: 0–6 % above (at 13 mm it
    is 0.4–2.9 % above, converging). The contact amplitudes, √(Σ over the pair of u²) since
    cos² + sin² = 1 at any angle, agree within 5 % of the mode's largest amplitude for the axial
    modes: the π of the n ≥ 1 mass normalisation (a factor √2 if wrong) and the 2π of n = 0."""
    from scipy.sparse.linalg import eigsh
    from skfem import Basis, BilinearForm, ElementTetP2, ElementVector, MeshTet
    from skfem.models.elasticity import linear_elasticity

    points, tetrahedra = revolve_tetrahedra(wheel_like_modes.profile, 0.02)
    basis = Basis(MeshTet(points, tetrahedra), ElementVector(ElementTetP2()))

    @BilinearForm
    def mass(u, v, w):
        return RHO * (u[0] * v[0] + u[1] * v[1] + u[2] * v[2])

    stiffness = linear_elasticity(*STEEL.lame).assemble(basis)
    mass_matrix = mass.assemble(basis)
    bore = basis.get_dofs(lambda x: np.hypot(x[0], x[1]) < WHEEL_LIKE.r_m.min() + 1e-6).flatten()
    free = np.setdiff1d(np.arange(basis.N), bore)
    values, vectors = eigsh(
        stiffness[free][:, free], k=10, M=mass_matrix[free][:, free], sigma=-1.0, which="LM"
    )
    order = np.argsort(values)
    frequencies = np.sqrt(values[order]) / (2 * math.pi)
    r_c, z_c = wheel_like_modes.contact_m
    node = int(np.argmin(np.hypot(points[0] - r_c, points[1]) + np.abs(points[2] - z_c)))
    assert (
        np.hypot(points[0, node] - r_c, points[2, node] - z_c) < 1e-9
        and abs(points[1, node]) < 1e-9
    )
    shapes = np.zeros((basis.N, len(order)))
    shapes[free] = vectors[:, order]
    axial, radial = (
        shapes[basis.nodal_dofs[2, node]],
        shapes[basis.nodal_dofs[0, node]],
    )  # θ = 0: x is radial
    assert [m.name for m in wheel_like_modes.modes] == ["0L1", "0L2", "0L0", "C0", "0L3", "C1"]
    start = 0
    for mode in wheel_like_modes.modes:
        twins = slice(start, start + (1 if mode.harmonic == 0 else 2))
        start = twins.stop
        ratio = frequencies[twins] / mode.natural_frequency_hz - 1
        assert np.all((0 <= ratio) & (ratio < 0.06)), (mode.name, ratio)
        # torsion (C0) moves the contact point along θ only: Φ_y = Φ_z = 0 (in 3-D to 1e-3);
        # the in-plane C1 (web shear) is the least resolved by the coarse 3-D mesh: 10 %
        share = 0.05 if mode.kind == "axial" else 0.1
        tolerance = share * max(abs(mode.phi_y[0]), abs(mode.phi_z[0]), 0.02)
        assert np.hypot.reduce(axial[twins]) == pytest.approx(abs(mode.phi_y[0]), abs=tolerance)
        assert np.hypot.reduce(radial[twins]) == pytest.approx(abs(mode.phi_z[0]), abs=tolerance)
    assert start == 10


# --- Mirror symmetry ----------------------------------------------------------------------------


def test_mirrored_section_same_frequencies_opposite_phi_y(wheel_like_modes):
    """z → −z: the same frequencies (to the mesh, which gmsh lays anew) and, for the same
    radial motion Φ_z, Φ_y of opposite sign (lateral offsets mirrored too)."""
    offsets = [-0.01, 0.0, 0.01]
    original = compute_wheel_modes(
        WHEEL_LIKE,
        max_frequency_hz=5000,
        harmonics=2,
        contact_z_m=WHEEL_LIKE_CONTACT_Z,
        lateral_offsets_m=offsets,
        mesh_size_m=0.006,
    )
    mirrored = compute_wheel_modes(
        WHEEL_LIKE.mirrored(),
        max_frequency_hz=5000,
        harmonics=2,
        contact_z_m=-WHEEL_LIKE_CONTACT_Z,
        lateral_offsets_m=offsets,
        mesh_size_m=0.006,
    )
    assert [m.name for m in mirrored.modes] == [m.name for m in original.modes]
    for a, b in zip(original.modes, mirrored.modes):
        assert b.natural_frequency_hz == pytest.approx(a.natural_frequency_hz, rel=2e-4)
        phi_z_b, phi_y_b = b.phi_z[::-1], b.phi_y[::-1]  # offset +d on one is −d on the other
        sign = np.sign(phi_z_b @ a.phi_z)
        largest = max(np.abs(np.concatenate([a.phi_y, a.phi_z])).max(), 0.01)  # C0: all 0
        np.testing.assert_allclose(sign * phi_z_b, a.phi_z, atol=2e-3 * largest)
        np.testing.assert_allclose(sign * phi_y_b, -a.phi_y, atol=2e-3 * largest)


# --- The shipped wheel: mesh convergence and the file it ships --------------------------------


@pytest.fixture(scope="module")
def shipped_profile():
    from squeal_ros.cli import read_profile_csv
    from squeal_ros.wheel_file import resolve_data_file

    return read_profile_csv(str(resolve_data_file("generic_metro_0p85.csv", "wheels")))


def test_shipped_profile_contact_on_the_nominal_rolling_line(shipped_profile):
    assert shipped_profile.nominal_contact_z() == pytest.approx(0.07)
    assert shipped_profile.tread_radius(0.07) == pytest.approx(0.425)


def test_shipped_wheel_converges_on_halving_the_mesh_and_is_the_shipped_file(shipped_profile):
    """n = 0–3 (the modes that squeal first) at the default 10 mm and at 5 mm: frequencies and
    contact amplitudes change by < 0.5 % (amplitudes: of the mode's largest); the default run
    gives the shipped wheel file to its printed digits."""
    from squeal_ros.wheel_file import load_wheel

    offsets = [-0.03, -0.02, -0.01, 0.0, 0.01, 0.02, 0.03]
    default = compute_wheel_modes(
        shipped_profile, harmonics=3, lateral_offsets_m=offsets, mesh_size_m=0.01
    )
    fine = compute_wheel_modes(
        shipped_profile, harmonics=3, lateral_offsets_m=offsets, mesh_size_m=0.005
    )
    assert [m.name for m in fine.modes] == [m.name for m in default.modes]
    for a, b in zip(default.modes, fine.modes):
        assert b.natural_frequency_hz == pytest.approx(a.natural_frequency_hz, rel=5e-3)
        amplitudes_a, amplitudes_b = (
            np.concatenate([a.phi_y, a.phi_z]),
            np.concatenate([b.phi_y, b.phi_z]),
        )
        assert (
            np.abs(amplitudes_b - amplitudes_a).max() <= 5e-3 * np.abs(amplitudes_a).max() + 1e-9
        )
    shipped = load_wheel("generic_metro_0p85.yaml")
    np.testing.assert_allclose(shipped.offsets_m, offsets)
    for mode in default.modes:
        if mode.kind == "circumferential" and mode.harmonic == 0:
            assert mode.name not in shipped.names  # torsion: no displacement at the contact
            continue
        i = shipped.index(mode.name)
        assert shipped.natural_frequency_hz[i] == pytest.approx(
            mode.natural_frequency_hz, rel=1e-5
        )
        np.testing.assert_allclose(shipped.phi_y[:, i], mode.phi_y, rtol=1e-5, atol=1e-8)
        np.testing.assert_allclose(shipped.phi_z[:, i], mode.phi_z, rtol=1e-5, atol=1e-8)


# --- Input validation ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "r, z, message",
    [
        ([0.1, 0.2], [0.0, 0.0], "at least 3"),
        ([0.0, 0.2, 0.2], [0.0, 0.0, 0.1], "r_m must be > 0"),
        ([0.1, 0.3, 0.1, 0.2], [0.0, 0.1, 0.1, 0.0], "not a simple polygon"),
        ([0.1, 0.2, float("nan")], [0.0, 0.0, 0.1], "finite"),
        ([0.1, 0.2, 0.3], [0.0, 0.0, 0.0], "no area"),
        ([0.1, 0.1, 0.2, 0.2], [0.0, 0.0, 0.1, 0.0], "repeats"),
    ],
)
def test_bad_profiles_are_rejected_with_one_line(r, z, message):
    with pytest.raises(ProfileError, match=message) as error:
        Profile.from_points(r, z)
    assert "\n" not in str(error.value)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=0, max_size=8))
def test_any_point_list_is_a_profile_or_a_profile_error(points):
    try:
        profile = Profile.from_points([p[0] for p in points], [p[1] for p in points])
    except ProfileError as error:
        assert "\n" not in str(error)
        return
    area = 0.5 * np.sum(
        profile.r_m * np.roll(profile.z_m, -1) - np.roll(profile.r_m, -1) * profile.z_m
    )
    assert area > 0 and profile.r_m.min() > 0 and len(profile.r_m) >= 3


# --- The command and the wheel file it writes --------------------------------------------------


def _write_csv(path, profile):
    path.write_text(
        "# a wheel-like test section\nr_m,z_m\n"
        + "".join(f"{r:.6f},{z:.6f}\n" for r, z in profile.points)
    )
    return str(path)


def test_wheel_modes_command_writes_a_wheel_file_every_command_reads(tmp_path, capsys):
    import json

    from squeal_ros.cli import main
    from squeal_ros.wheel_file import load_wheel

    csv = _write_csv(tmp_path / "section.csv", WHEEL_LIKE)
    (tmp_path / "damping.yaml").write_text("default: 0.002\n0L2: 0.0005\n")
    output, plot = tmp_path / "small.yaml", tmp_path / "small.png"
    argv = [
        "wheel-modes",
        csv,
        "--output",
        str(output),
        "--mesh-size",
        "0.008",
        "--max-frequency-hz",
        "4500",
        "--contact-z",
        "0.025",
        "--lateral-offsets",
        "-0.005",
        "0",
        "0.005",
        "--damping-file",
        str(tmp_path / "damping.yaml"),
        "--json",
        "--plot",
        str(plot),
    ]
    assert main(argv) == 0
    printed = json.loads(capsys.readouterr().out)
    assert [m["name"] for m in printed["modes"]] == ["0L1", "0L2", "0L0", "C0"]
    assert printed["contact_r_m"] == pytest.approx(0.12) and printed["lateral_offsets_m"] == [
        -0.005,
        0.0,
        0.005,
    ]
    wheel = load_wheel(str(output))
    assert wheel.names == ("0L1", "0L2", "0L0")  # C0, torsion, has no contact displacement
    assert list(wheel.damping) == [0.002, 0.0005, 0.002]
    by_name = {m["name"]: m for m in printed["modes"]}
    for i, name in enumerate(wheel.names):
        assert wheel.natural_frequency_hz[i] == pytest.approx(
            by_name[name]["natural_frequency_hz"], rel=1e-5
        )
        np.testing.assert_allclose(wheel.phi_z[:, i], by_name[name]["phi_z"], rtol=1e-5)
    assert "Made by squeal-ros wheel-modes" in output.read_text().splitlines()[0]
    assert plot.stat().st_size > 10_000
    assert main(["stability", "--wheel", str(output), "--json"]) == 0
    assert [m["name"] for m in json.loads(capsys.readouterr().out)["modes"]] == list(wheel.names)


@pytest.mark.parametrize(
    "content, options, message",
    [
        ("r,z\n0.1,0\n0.2,0\n0.2,0.1\n", [], "needs a header line 'r_m,z_m'"),
        ("r_m,z_m\n0.1,0\n0.2,x\n0.2,0.1\n", [], "data row 2"),
        (
            "r_m,z_m\n0.1,0\n0.2,0\n0.2,0.1\n",
            ["--contact-z", "0.5"],
            "contact z = 0.5 m lies outside",
        ),
        ("r_m,z_m\n0.1,0\n0.2,0\n0.2,0.1\n", ["--bore", "glued"], "invalid choice"),
        (
            "r_m,z_m\n0.1,0\n0.2,0\n0.2,0.1\n",
            ["--mesh-size", "-1"],
            "mesh size -1.0 m must be positive",
        ),
        (
            "r_m,z_m\n0.1,0\n0.2,0\n0.2,0.1\n",
            ["--poisson-ratio", "0.5"],
            "Poisson's ratio 0.5 must be within",
        ),
        ("r_m,z_m\n-0.1,0\n0.2,0\n0.2,0.1\n", [], "every r_m must be > 0"),
        ("r_m,z_m\n0.1,0.05\n0.2,0\n0.2,0.1\n", [], "needs the bore as an edge"),
    ],
)
def test_wheel_modes_bad_input_is_one_line_exit_2(tmp_path, capsys, content, options, message):
    from squeal_ros.cli import main

    path = tmp_path / "bad.csv"
    path.write_text(content)
    assert main(["wheel-modes", str(path), "--contact-z", "0.05", *options]) == 2
    error = capsys.readouterr().err
    assert message in error and error.count("\n") == 1


def test_format_wheel_round_trips_through_load_wheel(tmp_path):
    from squeal_ros.wheel_file import format_wheel, load_wheel, write_wheel

    modes = [
        {
            "name": "0L2",
            "natural_frequency_hz": 430.4291,
            "damping": 1e-4,
            "phi_y": [0.112, 0.1126],
            "phi_z": [-3.2e-7, 5e-3],
            "comment": "n = 2",
        },
        {
            "name": "1e5",
            "natural_frequency_hz": 2e3,
            "damping": 0.0,
            "phi_y": [1.0, 2.0],
            "phi_z": [0.0, -0.0],
        },
    ]
    path = tmp_path / "w.yaml"
    write_wheel(
        path,
        format_wheel(
            "w", "test: a description", modes, [-0.01, 0.01], header="line one\nline two"
        ),
    )
    wheel = load_wheel(str(path))
    assert wheel.names == ("0L2", "1e5")
    np.testing.assert_allclose(wheel.phi_z[:, 0], [-3.2e-7, 5e-3])
    assert list(wheel.natural_frequency_hz) == [430.429, 2000.0] and list(wheel.damping) == [
        1e-4,
        0.0,
    ]
    assert not list(tmp_path.glob(".*.tmp"))
