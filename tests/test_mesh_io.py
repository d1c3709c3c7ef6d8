"""Reading, writing and validating meshes; every bad input gives an error naming file and problem."""

from __future__ import annotations

import gzip
import logging
import os

import numpy as np
import pytest

from shrecbench.core import Mesh, MeshError, read_mesh, write_mesh
from shrecbench.core.geometry.validate import inspect_mesh
from shrecbench.testing import icosphere

SQUARE_V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
SQUARE_F = np.array([[0, 1, 2], [0, 2, 3]])


@pytest.mark.parametrize("suffix", [".off", ".obj", ".ply", ".off.gz", ".obj.gz", ".ply.gz"])
def test_round_trip_keeps_vertices_and_faces(tmp_path, suffix):
    mesh = icosphere(2)
    path = write_mesh(mesh, tmp_path / f"s{suffix}")
    back = read_mesh(path)
    assert back.n_vertices == mesh.n_vertices and back.n_faces == mesh.n_faces
    np.testing.assert_allclose(back.vertices, mesh.vertices, atol=1e-6)
    assert {tuple(sorted(f)) for f in back.faces.tolist()} == {tuple(sorted(f)) for f in mesh.faces.tolist()}


def test_stl_round_trip_keeps_the_surface(tmp_path):
    mesh = icosphere(2)
    back = read_mesh(write_mesh(mesh, tmp_path / "s.stl"))
    assert back.n_faces == mesh.n_faces
    assert back.n_vertices == mesh.n_vertices  # pymeshlab welds STL's per-face vertices back together
    np.testing.assert_allclose(np.sort(back.vertices, axis=0), np.sort(mesh.vertices, axis=0), atol=1e-6)


def test_off_round_trip_is_exact(tmp_path):
    mesh = icosphere(3)
    back = read_mesh(write_mesh(mesh, tmp_path / "s.off"))
    assert np.array_equal(back.vertices, mesh.vertices) and np.array_equal(back.faces, mesh.faces)
    assert back.content_hash == mesh.content_hash


def test_fast_off_reader_agrees_with_trimesh(tosca):
    trimesh = pytest.importorskip("trimesh")
    ours = read_mesh(tosca / "cat0.off")
    ref = trimesh.load(tosca / "cat0.off", process=False)
    assert np.array_equal(ours.vertices, np.asarray(ref.vertices))
    assert np.array_equal(ours.faces, np.asarray(ref.faces))


def test_off_with_comments_and_colors(tmp_path):
    path = tmp_path / "c.off"
    path.write_text("COFF\n# a comment\n4 2 0\n0 0 0 255 0 0 255\n1 0 0 1 2 3 4\n1 1 0 1 1 1 1\n0 1 0 0 0 0 0\n3 0 1 2\n3 0 2 3\n")
    mesh = read_mesh(path)
    np.testing.assert_array_equal(mesh.vertices, SQUARE_V)
    np.testing.assert_array_equal(mesh.faces, SQUARE_F)


def test_arrays_are_read_only_and_hash_ignores_name():
    mesh = Mesh.from_arrays(SQUARE_V, SQUARE_F, name="a")
    with pytest.raises(ValueError):
        mesh.vertices[0, 0] = 5.0
    with pytest.raises(ValueError):
        mesh.faces[0, 0] = 1
    source = SQUARE_V.copy()
    other = Mesh.from_arrays(source, SQUARE_F, name="b")
    source[0, 0] = 9.0  # the mesh owns its data
    assert other.vertices[0, 0] == 0.0
    assert mesh.content_hash == other.content_hash
    assert mesh.content_hash != mesh.with_vertices(SQUARE_V * 2).content_hash


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


BAD_FILES = {
    "missing": (None, "no such file"),
    "unknown.xyz": ("1 2 3\n", "unknown mesh format"),
    "noface.off": ("OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n", "no faces"),
    "empty.off": ("OFF\n0 0 0\n", "empty mesh"),
    "quad.off": ("OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n", "non-triangle face"),
    "nan.off": ("OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n", "NaN or infinite"),
    "inf.off": ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 inf 0\n3 0 1 2\n", "NaN or infinite"),
    "range.off": ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "face index out of range"),
    "negative.off": ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", "face index out of range"),
    "short.off": ("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "ends after 1 of 2 faces"),
    "notoff.off": ("PLY\n", "does not start with 'OFF'"),
    "quad.obj": ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", "non-triangle face"),
    "points.obj": ("v 0 0 0\nv 1 0 0\nv 1 1 0\n", "no faces"),
    "garbage.ply": ("this is not a ply file\n", "cannot parse as PLY"),
}


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_files_give_errors_naming_file_and_problem(tmp_path, name):
    text, problem = BAD_FILES[name]
    path = tmp_path / name if text is None else _write(tmp_path, name, text)
    cwd = os.getcwd()
    with pytest.raises(MeshError) as info:
        read_mesh(path)
    message = str(info.value)
    assert str(path) in message
    assert problem in message
    assert os.getcwd() == cwd  # MeshLab moves into the file's folder on a failed load; we move back


def test_corrupt_gzip_is_a_mesh_error(tmp_path):
    path = tmp_path / "bad.off.gz"
    path.write_bytes(gzip.compress(b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")[:-6])
    with pytest.raises(MeshError, match="cannot read file"):
        read_mesh(path)


def test_survivable_problems_are_reported_not_fatal(tmp_path, caplog):
    vertices = np.vstack([SQUARE_V, SQUARE_V[:1], [[5, 5, 5]], SQUARE_V + [0, 0, 3]])
    faces = np.vstack([SQUARE_F, [[0, 0, 1]], SQUARE_F + 6])  # repeated index; second component
    report = inspect_mesh(vertices, faces)
    assert report.degenerate_faces == 1
    assert report.duplicate_vertices == 1
    assert report.unreferenced_vertices == 2  # the duplicate and the lone point
    assert report.components == 2
    path = write_mesh(Mesh(vertices, faces, "m"), tmp_path / "m.off")
    with caplog.at_level(logging.WARNING):
        mesh = read_mesh(path)
    assert mesh.n_vertices == 10
    assert "degenerate" in caplog.text and "connected components" in caplog.text


def test_nonmanifold_edges_are_reported():
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], dtype=float)
    faces = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    assert inspect_mesh(vertices, faces).nonmanifold_edges == 1
