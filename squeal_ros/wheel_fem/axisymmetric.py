"""Axisymmetric linear elasticity with Fourier harmonics (scikit-fem, P2 triangles).

The displacement of harmonic n ≥ 0 in cylindrical (r, θ, z) is

    u_r = U_r(r, z) cos nθ,   u_θ = U_θ(r, z) sin nθ,   u_z = U_z(r, z) cos nθ

(for n = 0, u_θ = U_θ is torsion), so that one mesh of the cross-section (r, z) solves every
n. The strains are linear in n, ε = ε₀(U) + n ε₁(U):

    ε_rr = U_r,r   ε_θθ = (U_r + n U_θ)/r   ε_zz = U_z,z   γ_rz = U_r,z + U_z,r
    γ_rθ = U_θ,r − U_θ/r − n U_r/r          γ_θz = U_θ,z − n U_z/r

(each times cos nθ, and sin nθ for the two shears with θ). Integrating over θ, the 3-D
stiffness and mass of the harmonic are c_n ∫∫ (·) r dr dz with c_n = ∫₀^2π cos² nθ dθ =
∫₀^2π sin² nθ dθ = π for n ≥ 1 and c_0 = 2π. The matrices are assembled with that factor,
so an eigenvector with UᵀMU = 1 is mass-normalised over the whole 3-D wheel (ΦᵀMΦ = I),
and U at a point is the mode's displacement per √kg where cos nθ = 1 (the antinode of the
cos nθ twin). K(n) = K₀₀ + n (K₀₁ + K₁₀) + n² K₁₁ is assembled once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse.linalg import LinearOperator, eigsh, splu
from skfem import Basis, BilinearForm, ElementTriP2, ElementVector, MeshTri

__all__ = ["Material", "AxisymmetricSection", "harmonic_weight", "STEEL"]


@dataclass(frozen=True)
class Material:
    """Isotropic linear elastic material: E (Pa), ν, ρ (kg/m³)."""

    young_modulus_pa: float
    poisson_ratio: float
    density_kg_m3: float

    def __post_init__(self):
        if not (math.isfinite(self.young_modulus_pa) and self.young_modulus_pa > 0):
            raise ValueError(f"Young's modulus {self.young_modulus_pa!r} Pa must be positive")
        if not (-1 < self.poisson_ratio < 0.5):
            raise ValueError(f"Poisson's ratio {self.poisson_ratio!r} must be within (-1, 0.5)")
        if not (math.isfinite(self.density_kg_m3) and self.density_kg_m3 > 0):
            raise ValueError(f"density {self.density_kg_m3!r} kg/m^3 must be positive")

    @property
    def lame(self) -> tuple[float, float]:
        """Lamé's λ and μ (Pa)."""
        e, nu = self.young_modulus_pa, self.poisson_ratio
        return e * nu / ((1 + nu) * (1 - 2 * nu)), e / (2 * (1 + nu))


STEEL = Material(210e9, 0.3, 7850.0)
"""Wheel steel (the paper's E and ν; ρ of carbon steel)."""


def harmonic_weight(n: int) -> float:
    """c_n = ∫₀^2π cos² nθ dθ: 2π for n = 0, π for n ≥ 1."""
    return 2 * math.pi if n == 0 else math.pi


# components of the displacement vector: U_r, U_θ, U_z; gradients along (r, z)
_R, _T, _Z = 0, 1, 2


def _strain_part(u, r, order):
    """ε₀ (order 0) or ε₁ (order 1) of ``u`` as (ε_rr, ε_θθ, ε_zz, γ_rz, γ_rθ, γ_θz)."""
    value, grad = np.asarray(u), u.grad
    if order == 0:
        return (
            grad[_R][0],
            value[_R] / r,
            grad[_Z][1],
            grad[_R][1] + grad[_Z][0],
            grad[_T][0] - value[_T] / r,
            grad[_T][1],
        )
    return (0.0, value[_T] / r, 0.0, 0.0, -value[_R] / r, -value[_Z] / r)


def _energy(a, b, lam, mu):
    """Strain energy density product a : C : b of two engineering strain 6-tuples (Pa)."""
    trace_a, trace_b = a[0] + a[1] + a[2], b[0] + b[1] + b[2]
    normal = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    shear = a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
    return lam * trace_a * trace_b + 2 * mu * normal + mu * shear


class AxisymmetricSection:
    """Stiffness and mass of one meshed cross-section, for every Fourier harmonic.

    ``points`` (2, N) are (r, z) in m, ``triangles`` (3, T); ``clamped`` the boolean mask of
    mesh vertices whose displacement is fixed (the bore when pressed on the axle).
    """

    def __init__(self, points, triangles, material: Material, clamped=None):
        self.mesh = MeshTri(np.asarray(points, dtype=float), np.asarray(triangles, dtype=np.int64))
        self.material = material
        self.basis = Basis(self.mesh, ElementVector(ElementTriP2(), 3))
        lam, mu = material.lame
        rho = material.density_kg_m3

        def form(i, j):
            @BilinearForm
            def stiffness(u, v, w):
                r = w.x[0]
                return _energy(_strain_part(u, r, i), _strain_part(v, r, j), lam, mu) * r

            return stiffness

        @BilinearForm
        def mass(u, v, w):
            return rho * (u[0] * v[0] + u[1] * v[1] + u[2] * v[2]) * w.x[0]

        self._k00 = form(0, 0).assemble(self.basis)
        k01 = form(0, 1).assemble(self.basis)
        self._k01 = k01 + k01.T
        self._k11 = form(1, 1).assemble(self.basis)
        self._mass = mass.assemble(self.basis)
        fixed = np.zeros(self.basis.N, dtype=bool)
        if clamped is not None and np.any(clamped):
            facets = np.all(np.asarray(clamped)[self.mesh.facets], axis=0) & np.isin(
                np.arange(self.mesh.facets.shape[1]), self.mesh.boundary_facets()
            )
            fixed[self.basis.get_dofs(facets=np.flatnonzero(facets)).flatten()] = True
        self.free_dofs = np.flatnonzero(~fixed)

    @property
    def dof_count(self) -> int:
        return self.basis.N

    def matrices(self, n: int):
        """(K, M) of harmonic n over the whole 3-D body (N/m, kg), c_n included."""
        weight = harmonic_weight(n)
        return weight * (self._k00 + n * self._k01 + n * n * self._k11), weight * self._mass

    def modes(
        self, n: int, max_frequency_hz: float, min_frequency_hz: float = 1.0, batch: int = 12
    ):
        """Natural frequencies (Hz, ascending) and mass-normalised shapes (N_dofs, k)
        of harmonic n.

        Every mode from ``min_frequency_hz`` (below it: rigid-body motions of a free wheel,
        dropped) up to ``max_frequency_hz``, by scipy's shift-invert Lanczos (eigsh) around 0.
        """
        stiffness, mass = self.matrices(n)
        k_free = stiffness[self.free_dofs][:, self.free_dofs].tocsc()
        m_free = mass[self.free_dofs][:, self.free_dofs].tocsc()
        size = len(self.free_dofs)
        shift = -((2 * math.pi * min_frequency_hz) ** 2)
        # (K − σM)⁻¹ once per harmonic, ordered for a symmetric matrix
        # (a third less fill than COLAMD)
        factor = splu((k_free - shift * m_free).tocsc(), permc_spec="MMD_AT_PLUS_A")
        inverse = LinearOperator(k_free.shape, matvec=factor.solve, dtype=float)
        count = min(batch, size - 2)
        while True:
            values, vectors = eigsh(
                k_free, k=count, M=m_free, sigma=shift, OPinv=inverse, which="LM"
            )
            order = np.argsort(values)
            values, vectors = values[order], vectors[:, order]
            frequencies = np.sqrt(np.maximum(values, 0.0)) / (2 * math.pi)
            if frequencies[-1] > max_frequency_hz or count >= size - 2:
                break
            count = min(2 * count, size - 2)
        keep = (frequencies >= min_frequency_hz) & (frequencies <= max_frequency_hz)
        shapes = np.zeros((self.basis.N, int(keep.sum())))
        shapes[self.free_dofs] = vectors[:, keep]
        return frequencies[keep], shapes

    def component_at_vertices(self, shapes, component: int) -> np.ndarray:
        """Nodal values (N_vertices, k) of one displacement component (0 = r, 1 = θ, 2 = z)."""
        return np.asarray(shapes)[self.basis.nodal_dofs[component]]

    def component_at(self, shapes, component: int, points) -> np.ndarray:
        """Values (P, k) of one displacement component at points (2, P) inside the section."""
        sub_basis = self.basis.split_bases()[component]
        dofs = self.basis.split_indices()[component]
        return sub_basis.probes(np.asarray(points, dtype=float)) @ np.asarray(shapes)[dofs]

    def kinetic_fractions(self, shapes) -> np.ndarray:
        """Share (3, k) of each mode's kinetic energy in u_r, u_θ, u_z (each column sums to 1)."""
        shapes = np.asarray(shapes)
        parts = []
        for dofs in self.basis.split_indices():
            block = self._mass[dofs][:, dofs]
            parts.append(np.einsum("ik,ik->k", shapes[dofs], block @ shapes[dofs]))
        parts = np.asarray(parts)
        return parts / parts.sum(axis=0)
