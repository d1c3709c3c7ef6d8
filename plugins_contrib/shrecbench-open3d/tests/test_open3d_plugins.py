"""ISS and FPFH: exact vertex indices, unit-free radii, closed forms, determinism, conformance."""

import numpy as np
import pytest

from shrecbench.core import Registry, ShapeContext
from shrecbench.testing import grid_plane, icosphere, parametrize_plugin_checks, tosca_dir

pytest.importorskip("open3d")

from shrecbench_open3d import kernels  # noqa: E402


def _registry() -> tuple[Registry, bool]:
    """The installed registry, or (not installed) one with this checkout's plugin module added."""
    registry = Registry.discover()
    installed = "ISS" in registry.names("detector")
    if not installed:
        registry.add_plugin("shrecbench_open3d.plugin", "open3d")
    return registry, installed


def _bumpy_ellipsoid():  # type: ignore[no-untyped-def]
    sphere = icosphere(4)
    v = sphere.vertices
    bumps = 1 + 0.25 * np.exp(-((v[:, 0] - 0.8) ** 2 + v[:, 1] ** 2) / 0.05) + 0.2 * np.exp(-(v[:, 2] - 1) ** 2 / 0.03)
    return sphere.with_vertices(v * bumps[:, None] * np.array([1.0, 0.7, 1.4]))


def test_rows_of_finds_exact_vertices():
    vertices = np.array([[0.0, 0, 0], [1, 2, 3], [1, 2, 3], [0.5, 0.25, 1]])
    np.testing.assert_array_equal(kernels.rows_of(vertices[[3, 1, 0]], vertices), [3, 1, 0])
    with pytest.raises(ValueError):
        kernels.rows_of(np.array([[1.0, 2, 3.0000001]]), vertices)


def test_iss_points_are_the_keypoints_open3d_returns():
    import open3d as o3d

    mesh = _bumpy_ellipsoid()
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.array(mesh.vertices)))
    keypoints = np.asarray(o3d.geometry.keypoint.compute_iss_keypoints(cloud, 0.3, 0.2).points)
    rows = kernels.iss_keypoints(mesh.vertices, 0.3, 0.2)
    assert rows.size == keypoints.shape[0] > 0
    found = {tuple(p) for p in keypoints}
    assert {tuple(p) for p in mesh.vertices[rows]} == found


def test_fpfh_of_a_plane_is_the_closed_form():
    # all normals equal: alpha = phi = theta = 0 for every pair, so each 11-bin histogram puts its
    # whole mass (open3d: 100 for the point's SPFH + 100 for its neighbours') in its middle bin
    plane = grid_plane(15)
    histograms = kernels.fpfh(plane.vertices, ShapeContext(plane).vertex_normals, 0.2)
    expected = np.zeros(33)
    expected[[5, 16, 27]] = 200.0
    np.testing.assert_allclose(histograms, np.broadcast_to(expected, histograms.shape), atol=1e-9)


def test_sparse_fpfh_equals_the_dense_rows():
    registry, _ = _registry()
    mesh = _bumpy_ellipsoid()
    ctx = ShapeContext(mesh, length_unit=0.02)
    rows = np.array([5, 900, 17, 2000])
    descriptor = registry.create("descriptor", "SFPFH")
    np.testing.assert_array_equal(descriptor.describe(mesh, ctx, rows), descriptor.describe(mesh, ctx, None)[rows])


def _shrunk(mesh, factor):  # type: ignore[no-untyped-def]
    return mesh.with_vertices(mesh.vertices * factor)


@pytest.mark.parametrize("name", ["ISS"])
def test_detector_is_unit_free_and_deterministic(name):
    registry, _ = _registry()
    mesh = _bumpy_ellipsoid()
    unit = 0.06  # so that the default radii (6 x 0.75 and 4 x 0.75 units) are 0.27 and 0.18
    detector = registry.create("detector", name)
    points = detector.detect(mesh, ShapeContext(mesh, length_unit=unit))
    assert points.size > 0
    np.testing.assert_array_equal(points, detector.detect(mesh, ShapeContext(mesh, length_unit=unit)))
    small = _shrunk(mesh, 0.01)
    np.testing.assert_array_equal(points, detector.detect(small, ShapeContext(small, length_unit=unit * 0.01)))


def test_fpfh_is_unit_free():
    registry, _ = _registry()
    mesh = _bumpy_ellipsoid()
    unit, rows = 0.02, np.arange(0, 2562, 37)
    descriptor = registry.create("descriptor", "FPFH")
    big = descriptor.describe(mesh, ShapeContext(mesh, length_unit=unit), rows)
    small = _shrunk(mesh, 0.01)
    tiny = descriptor.describe(small, ShapeContext(small, length_unit=unit * 0.01), rows)
    assert big.shape == (rows.size, 33)
    np.testing.assert_allclose(tiny, big, atol=1e-6)


def test_tosca_iss_is_scale_free():
    root = tosca_dir()
    if root is None:
        pytest.skip("no TOSCA data")
    from shrecbench.core import read_mesh

    registry, _ = _registry()
    mesh = read_mesh(root / "cat0.off")
    ctx = ShapeContext(mesh)
    small = _shrunk(mesh, 0.01)
    detector = registry.create("detector", "ISS")
    points = detector.detect(mesh, ctx)
    assert 20 < points.size < 2000
    np.testing.assert_array_equal(points, detector.detect(small, ShapeContext(small, length_unit=ctx.length_unit * 0.01)))


@parametrize_plugin_checks(registry=_registry()[0], names=["ISS", "FPFH", "SFPFH"])
def test_conformance(check):
    check()


def test_sparse_setting_describes_iss_points():
    registry, _ = _registry()
    assert registry.get("descriptor", "SFPFH").detector == "ISS"
    assert registry.get("descriptor", "FPFH").detector is None


def test_discovered_through_the_entry_point():
    registry, installed = _registry()
    if not installed:
        pytest.skip("shrecbench-open3d is not installed (pip install -e plugins_contrib/shrecbench-open3d)")
    for kind, name in (("detector", "ISS"), ("descriptor", "FPFH")):
        info = registry.get(kind, name)
        assert (info.distribution, info.distribution_version) == ("shrecbench-open3d", "0.1.0")


def test_listed_with_distribution_and_version_when_installed():
    import json
    import subprocess
    import sys

    _, installed = _registry()
    if not installed:
        pytest.skip("shrecbench-open3d is not installed (pip install -e plugins_contrib/shrecbench-open3d)")
    out = subprocess.run([sys.executable, "-m", "shrecbench", "list", "--json"], capture_output=True, text=True, check=True)
    listed = {(e["kind"], e["name"]): e for e in json.loads(out.stdout)}
    for kind, name in (("detector", "ISS"), ("descriptor", "FPFH"), ("descriptor", "SFPFH")):
        assert (listed[(kind, name)]["distribution"], listed[(kind, name)]["distribution_version"]) == ("shrecbench-open3d", "0.1.0")
