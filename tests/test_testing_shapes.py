"""The conformance kit's shapes, motions, renumberings and comparisons (``shrecbench.testing``)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from shrecbench.core import ShapeContext
from shrecbench.core.geometry.basic import face_areas
from shrecbench.core.geometry.validate import inspect_mesh
from shrecbench.testing import RigidMotion, horseshoe, lumpy_sphere, permute_vertices
from shrecbench.testing.compare import close, difference, fingerprint


@pytest.mark.parametrize("mesh", [lumpy_sphere(3), lumpy_sphere(4), horseshoe()], ids=lambda m: m.name)
def test_kit_shapes_are_clean_closed_oriented_surfaces(mesh):
    report = inspect_mesh(mesh.vertices, mesh.faces)
    assert report.ok and report.components == 1 and report.boundary_edges == 0 and report.flipped_edges == 0, report
    v, f = mesh.vertices, mesh.faces
    volume = np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6
    assert volume > 0  # outward normals
    assert mesh.n_vertices - 3 * mesh.n_faces // 2 + mesh.n_faces == 2  # Euler characteristic of a sphere


def test_kit_shapes_have_no_symmetric_ties():
    """Generic shapes: no two vertices at the same distance from the centroid (ties would make
    invariance checks depend on rounding)."""
    for mesh in (lumpy_sphere(3), horseshoe()):
        d = np.linalg.norm(mesh.vertices - mesh.vertices.mean(axis=0), axis=1)
        gaps = np.diff(np.sort(d))
        assert gaps.min() > 1e-9 * d.max()


def test_a_rigid_motion_is_proper_and_keeps_lengths():
    motion = RigidMotion.random(3, distance=4.0)
    np.testing.assert_allclose(motion.rotation.T @ motion.rotation, np.eye(3), atol=1e-12)
    assert np.linalg.det(motion.rotation) == pytest.approx(1.0)
    assert np.linalg.norm(motion.translation) == pytest.approx(4.0)
    mesh = lumpy_sphere(2)
    moved = motion.mesh(mesh)
    np.testing.assert_allclose(face_areas(moved.vertices, moved.faces), face_areas(mesh.vertices, mesh.faces), rtol=1e-12)
    assert not np.allclose(moved.vertices, mesh.vertices)


def test_permuting_vertices_keeps_the_surface_and_renumbers_it():
    mesh = lumpy_sphere(2)
    renumbered, order = permute_vertices(mesh, seed=5)
    assert sorted(order) == list(range(mesh.n_vertices)) and not np.array_equal(order, np.arange(mesh.n_vertices))
    np.testing.assert_array_equal(renumbered.vertices, mesh.vertices[order])
    # the same triangles, as sets of positions
    before = {tuple(sorted(map(tuple, mesh.vertices[f]))) for f in mesh.faces}
    after = {tuple(sorted(map(tuple, renumbered.vertices[f]))) for f in renumbered.faces}
    assert before == after
    assert ShapeContext(renumbered).area == pytest.approx(ShapeContext(mesh).area, rel=1e-12)


def test_difference_names_what_differs():
    a = np.arange(4.0)
    assert difference(a, a.copy()) is None
    assert difference(np.array([np.nan]), np.array([np.nan])) is None
    assert "dtypes float64 and float32" in difference(a, a.astype(np.float32))
    assert "1 of 4 entries differ" in difference(a, a + np.array([0, 0, 1, 0]))
    assert "shapes" in difference(a, a[:3])
    m = sp.csr_matrix(np.eye(3))
    assert difference(m, m.copy()) is None and "entries differ" in difference(m, 2 * m)
    assert "['x']" in difference({"x": 1.0, "y": (a,)}, {"x": 1.0})
    assert "value['y'][0]" in difference({"y": (a,)}, {"y": (a + 1,)})


def test_fingerprint_sees_a_change_inside_a_container():
    value = {"pair": (np.zeros(3), sp.csr_matrix(np.eye(2))), "list": [1, 2]}
    before = fingerprint(value)
    value["pair"][1].data[0] = 5.0
    assert fingerprint(value) != before
    value["pair"][1].data[0] = 1.0
    assert fingerprint(value) == before
    value["list"].append(3)
    assert fingerprint(value) != before


def test_close_is_relative_to_the_largest_value():
    a = np.array([[1000.0, 1.0], [2.0, 3.0]])
    assert close(a, a + 1e-7, 1e-6) is None
    assert "1 of 2 rows" in close(a, a + np.array([[0, 0], [0, 0.01]]), 1e-6)
