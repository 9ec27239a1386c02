"""Triangle and tetrahedron meshes of a cross-section with gmsh (the ``fem`` extra)."""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np

from .profile import Profile

__all__ = ["insert_boundary_points", "triangulate", "revolve_tetrahedra"]


def insert_boundary_points(profile: Profile, points) -> Profile:
    """The polygon with ``points`` (each on one of its edges, shape (P, 2)) inserted as vertices
    (a point already a vertex is not repeated)."""
    vertices = [tuple(v) for v in profile.points]
    scale = max(np.ptp(profile.r_m), np.ptp(profile.z_m))
    for point in np.asarray(points, dtype=float).reshape(-1, 2):
        ring = np.asarray(vertices)
        if np.min(np.hypot(*(ring - point).T)) <= 1e-9 * scale:
            continue
        start, end = ring, np.roll(ring, -1, axis=0)
        edge = end - start
        t = np.einsum("ij,ij->i", point - start, edge) / np.einsum("ij,ij->i", edge, edge)
        distance = np.hypot(*(start + np.clip(t, 0, 1)[:, None] * edge - point).T)
        best = int(np.argmin(distance))
        if distance[best] > 1e-9 * scale:
            raise ValueError(f"point ({point[0]}, {point[1]}) m is not on the section's boundary")
        vertices.insert(best + 1, tuple(point))
    ring = np.asarray(vertices)
    return Profile(ring[:, 0].copy(), ring[:, 1].copy())


@contextmanager
def _gmsh_model(name: str):
    import gmsh  # the fem extra

    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay: well-shaped triangles
        gmsh.model.add(name)
        yield gmsh
    finally:
        gmsh.finalize()


def _nodes_and_elements(gmsh, element_type: int, dim: int):
    tags, coords, _ = gmsh.model.mesh.getNodes()
    coords = coords.reshape(-1, 3)
    order = np.argsort(tags)
    index = np.empty(int(tags.max()) + 1, dtype=np.int64)
    index[tags[order]] = np.arange(len(tags))
    _, element_nodes = gmsh.model.mesh.getElementsByType(element_type)
    cells = index[element_nodes.astype(np.int64)].reshape(-1, dim + 1)
    used = np.unique(cells)
    renumber = np.full(len(tags), -1, dtype=np.int64)
    renumber[used] = np.arange(len(used))
    return coords[used, :dim].T.copy(), renumber[cells].T.copy()


def triangulate(profile: Profile, size_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Straight-sided triangles of edge ≈ ``size_m`` filling the polygon, every polygon vertex a
    node.

    Returns points (2, N) as (r, z) and triangles (3, T).
    """
    with _gmsh_model("section") as gmsh:
        geo = gmsh.model.geo
        tags = [geo.addPoint(r, z, 0.0, size_m) for r, z in profile.points]
        lines = [geo.addLine(a, b) for a, b in zip(tags, tags[1:] + tags[:1])]
        geo.addPlaneSurface([geo.addCurveLoop(lines)])
        geo.synchronize()
        gmsh.model.mesh.generate(2)
        return _nodes_and_elements(gmsh, 2, 2)


def revolve_tetrahedra(profile: Profile, size_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Tetrahedra of edge ≈ ``size_m`` filling the solid of revolution of the section about the
    z axis.

    Returns points (3, N) as (x, y, z) with r = √(x² + y²), and tetrahedra (4, T).
    """
    with _gmsh_model("wheel") as gmsh:
        occ = gmsh.model.occ
        tags = [occ.addPoint(r, 0.0, z, size_m) for r, z in profile.points]
        lines = [occ.addLine(a, b) for a, b in zip(tags, tags[1:] + tags[:1])]
        surface = occ.addPlaneSurface([occ.addCurveLoop(lines)])
        occ.revolve([(2, surface)], 0, 0, 0, 0, 0, 1, 2 * np.pi)
        occ.removeAllDuplicates()
        occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", size_m)
        gmsh.model.mesh.generate(3)
        return _nodes_and_elements(gmsh, 4, 3)
