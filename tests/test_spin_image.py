"""Spin images (Johnson & Hebert 1999): binning by hand, a plane, rigid motions, a brute-force reference."""

from __future__ import annotations

import numpy as np
import pytest

from shrecbench.core import Mesh, ShapeContext, default_registry
from shrecbench.plugins.spin_image import kernels
from shrecbench.testing import check_plugin, grid_plane, icosphere


def brute_force_spin_image(vertices, normals, centre, bin_size, width, support_angle):
    """One spin image, point by point, straight from Johnson & Hebert's definitions."""
    image = np.zeros((width, width))
    beta_max = (width - 1) * bin_size / 2
    p, n = vertices[centre], normals[centre]
    for x, nx in zip(vertices, normals):
        if support_angle is not None and np.degrees(np.arccos(np.clip(n @ nx, -1, 1))) > support_angle:
            continue
        beta = float(n @ (x - p))
        alpha = float(np.sqrt(max(np.sum((x - p) ** 2) - beta**2, 0.0)))
        i_real, j_real = (beta_max - beta) / bin_size, alpha / bin_size
        if not (0 <= i_real <= width - 1 and 0 <= j_real <= width - 1):
            continue
        i, j = int(np.floor(i_real)), int(np.floor(j_real))
        b, a = i_real - i, j_real - j
        for di in (0, 1):
            for dj in (0, 1):
                share = (a if dj else 1 - a) * (b if di else 1 - b)
                if i + di < width and j + dj < width:
                    image[i + di, j + dj] += share
    return image


def test_bilinear_weights_by_hand():
    # One point at alpha = 2.25 bins, beta = 0.5 bins above the tangent plane, width 15
    # (beta = 0 is row 7): it lies a quarter of the way from column 2 to 3, halfway between rows 6 and 7.
    image = kernels.bilinear_accumulate(np.array([0]), np.array([2.25]), np.array([0.5]), 1, 1.0, 15)[0]
    expected = np.zeros((15, 15))
    expected[6, 2], expected[6, 3], expected[7, 2], expected[7, 3] = 0.375, 0.125, 0.375, 0.125
    np.testing.assert_allclose(image, expected)
    # Out of the support: alpha beyond (W - 1) b or |beta| beyond (W - 1) b / 2.
    outside = kernels.bilinear_accumulate(np.array([0, 0]), np.array([14.5, 1.0]), np.array([0.0, 7.5]), 1, 1.0, 15)
    assert outside.sum() == 0


def test_plane_puts_all_mass_in_the_beta_zero_row():
    plane = grid_plane(41, size=4.0)
    ctx = ShapeContext(plane)
    centre = np.array([20 * 41 + 20])  # the middle vertex
    si = default_registry().create("descriptor", "SI", {"resolution": "median"})
    image = si.describe(plane, ctx, centre).reshape(15, 15)
    assert image.sum() > 50
    assert image[7].sum() == pytest.approx(image.sum(), rel=1e-12)
    # Along the row the mass grows like the circumference 2 pi alpha (grid spacing 0.1 = bin size).
    assert np.all(np.diff(image[7, 1:10]) > 0)


def test_rigid_motion_invariance():
    rng = np.random.default_rng(3)
    sphere = icosphere(4)
    bumps = 1 + 0.1 * np.sin(3 * sphere.vertices[:, 0]) * np.cos(2 * sphere.vertices[:, 1])
    mesh = Mesh.from_arrays(sphere.vertices * bumps[:, None], sphere.faces)
    rotation, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    rotation *= np.sign(np.linalg.det(rotation))
    moved = mesh.with_vertices(mesh.vertices @ rotation.T + [10.0, -4.0, 2.5])
    centres = rng.choice(mesh.n_vertices, 25, replace=False)
    si = default_registry().create("descriptor", "SI", {"image_width": 11, "bin_size": 2.0})
    before = si.describe(mesh, ShapeContext(mesh), centres)
    after = si.describe(moved, ShapeContext(moved), centres)
    assert before.sum(axis=1).min() > 10
    np.testing.assert_allclose(after, before, atol=1e-6)


@pytest.mark.parametrize("support_angle", [None, 60.0])
def test_matches_brute_force(support_angle):
    rng = np.random.default_rng(5)
    sphere = icosphere(3)
    mesh = Mesh.from_arrays(sphere.vertices * rng.uniform(0.95, 1.05, (sphere.n_vertices, 1)), sphere.faces)
    normals = ShapeContext(mesh).vertex_normals
    centres = np.array([0, 17, 300, 17])  # a repeat is served twice
    got = kernels.spin_images(mesh.vertices, normals, centres, 0.1, 9, support_angle, budget=2000)
    for row, centre in enumerate(centres):
        expected = brute_force_spin_image(mesh.vertices, normals, centre, 0.1, 9, support_angle)
        np.testing.assert_allclose(got[row], expected, atol=1e-12)


def test_normalization_and_resolution():
    mesh = icosphere(3)
    ctx = ShapeContext(mesh)
    registry = default_registry()
    raw = registry.create("descriptor", "SI").describe(mesh, ctx, np.array([1, 2]))
    unit = registry.create("descriptor", "SI", {"normalize": "sum"}).describe(mesh, ctx, np.array([1, 2]))
    np.testing.assert_allclose(unit, raw / raw.sum(axis=1, keepdims=True))
    si = registry.create("descriptor", "SI", {"bin_size": 2.0, "resolution": "median"})
    assert si.bin_length(ctx) == pytest.approx(2 * np.median(ctx.edge_lengths))
    si = registry.create("descriptor", "SI", {"bin_size": 2.0, "resolution": "mean"})
    assert si.bin_length(ctx) == pytest.approx(2 * np.mean(ctx.edge_lengths))
    # the default: a fixed scene resolution of 0.5 TOSCA units, sqrt(area) / 140 mesh units each
    si = registry.create("descriptor", "SI", {"bin_size": 2.0})
    assert si.bin_length(ctx) == pytest.approx(2 * 0.5 * np.sqrt(ctx.area) / 140.0)


def test_registered_on_sp1_points():
    info = default_registry().get("descriptor", "SI")
    assert info.detector == "SP1" and not info.dense
    check_plugin("descriptor", "SI")


def test_dense_call_describes_every_vertex():
    mesh = icosphere(2)
    out = default_registry().create("descriptor", "SI").describe(mesh, ShapeContext(mesh), None)
    assert out.shape == (mesh.n_vertices, 225)
