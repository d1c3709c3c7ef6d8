"""Plugin discovery through entry points, guarded loading, conflicts, parameter validation."""

from __future__ import annotations

import importlib.metadata as metadata
import sys
import textwrap

import numpy as np
import pytest

from shrecbench.core import Param, ParameterError, PluginError, Registry, ShapeContext
from shrecbench.core.plugin.params import ParamSpec
from shrecbench.testing import check_plugin, icosphere

PLUGIN_SOURCE = textwrap.dedent(
    """
    import numpy as np
    from shrecbench.core import Param, hookimpl

    class Top:
        def __init__(self, count):
            self.count = count
        def detect(self, mesh, ctx):
            return np.argsort(-mesh.vertices[:, 2])[: self.count]

    @hookimpl
    def shrecbench_register_detectors(register):
        register("{name}", Top, summary="highest vertices", params=[Param("count", int, 3, "how many", low=1)])
    """
)


def make_distribution(root, dist, module, body, version="1.2.3", entry=None):
    """A minimal installed distribution: a module and a .dist-info with an entry point."""
    (root / f"{module}.py").write_text(body)
    info = root / f"{dist.replace('-', '_')}-{version}.dist-info"  # the normalized name, as installers write it
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: {version}\n")
    (info / "entry_points.txt").write_text(f"[shrecbench]\n{entry or module} = {module}\n")


@pytest.fixture
def site(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    for name in [m for m in sys.modules if m.startswith("fake_")]:
        del sys.modules[name]


def discover(site):
    return Registry.discover(metadata.entry_points(group="shrecbench"))


def test_a_third_party_distribution_is_discovered(site):
    make_distribution(site, "fake-top", "fake_top", PLUGIN_SOURCE.format(name="top"))
    registry = discover(site)
    info = registry.get("detector", "top")
    assert info.distribution == "fake-top" and info.version == "1.2.3"
    assert "random" in registry.names("detector")  # built-ins take the same path
    points = registry.create("detector", "top", {"count": 2}).detect(icosphere(1), None)
    assert len(points) == 2


def test_broken_plugins_are_reported_and_skipped(site):
    make_distribution(site, "fake-broken", "fake_broken", "raise RuntimeError('boom at import')\n")
    make_distribution(site, "fake-badhook", "fake_badhook", textwrap.dedent(
        """
        from shrecbench.core import hookimpl
        @hookimpl
        def shrecbench_register_detectors(register):
            raise ValueError('boom in hook')
        """))
    registry = discover(site)
    errors = {f.distribution: f.error for f in registry.failures}
    assert "boom at import" in errors["fake-broken"]
    assert "boom in hook" in errors["fake-badhook"]
    assert "fps" in registry.names("detector")


def test_two_plugins_claiming_one_name_is_an_error_naming_both(site):
    make_distribution(site, "fake-one", "fake_one", PLUGIN_SOURCE.format(name="top"))
    make_distribution(site, "fake-two", "fake_two", PLUGIN_SOURCE.format(name="top"))
    registry = discover(site)
    with pytest.raises(PluginError) as info:
        registry.get("detector", "top")
    assert "fake-one" in str(info.value) and "fake-two" in str(info.value)


def test_unknown_plugin_names_suggest_close_ones():
    registry = Registry.discover()
    with pytest.raises(PluginError, match="Did you mean 'random'"):
        registry.get("detector", "randon")
    with pytest.raises(PluginError, match="unknown plugin kind"):
        registry.get("detectors", "random")


@pytest.mark.parametrize(
    "params, message",
    [
        ({"count": -3}, "The 'count' parameter of detector 'random' must be an int in the range [1, inf); got -3."),
        ({"count": "many"}, "must be an int"),
        ({"weighting": "volume"}, "must be one of 'area', 'vertex'; got 'volume'"),
        ({"cuont": 3}, "detector 'random' has no parameter 'cuont'"),
    ],
)
def test_parameter_errors_name_parameter_value_and_allowed(params, message):
    with pytest.raises(ParameterError) as info:
        Registry.discover().create("detector", "random", params)
    assert message in str(info.value)


def test_parameters_from_the_command_line_are_converted():
    spec = ParamSpec.of([
        Param("n", int, 1, "", low=0), Param("x", float, 0.5, "", low=0, high=1, high_open=True),
        Param("flag", bool, False, ""), Param("r", float, None, "", nullable=True),
    ])
    assert spec.resolve({"n": "4", "x": "0.25", "flag": "yes", "r": "none"}, "t") == {"n": 4, "x": 0.25, "flag": True, "r": None}
    with pytest.raises(ParameterError, match=r"range \[0, 1\)"):
        spec.resolve({"x": 1.0}, "t")


def test_presets_replace_defaults_and_user_values_override_presets(site):
    make_distribution(site, "fake-preset", "fake_preset", textwrap.dedent(
        """
        from shrecbench.core import Param, hookimpl
        class D:
            def __init__(self, k):
                self.k = k
            def detect(self, mesh, ctx):
                import numpy as np
                return np.arange(self.k)
        @hookimpl
        def shrecbench_register_detectors(register):
            register("d5", D, summary="", params=[Param("k", int, 1, "")], preset={"k": 5})
        """))
    info = discover(site).get("detector", "d5")
    assert info.defaults() == {"k": 5}
    assert info.resolve({"k": 2}) == {"k": 2}


@pytest.mark.parametrize("name", ["random", "fps"])
def test_baseline_detectors_conform(name):
    check_plugin("detector", name, icosphere(3))


def test_random_detector_is_deterministic_and_weighting_matters(cat0):
    registry = Registry.discover()
    ctx = ShapeContext(cat0)
    a = registry.create("detector", "random", {"count": 2000, "weighting": "area"}).detect(cat0, ctx)
    b = registry.create("detector", "random", {"count": 2000, "weighting": "area"}).detect(cat0, ctx)
    c = registry.create("detector", "random", {"count": 2000, "weighting": "vertex"}).detect(cat0, ctx)
    assert np.array_equal(a, b)
    share = ctx.vertex_areas / ctx.area
    # area-uniform points cover mean vertex area close to the area-weighted mean; vertex-uniform to the plain mean
    assert share[a].mean() == pytest.approx((share**2).sum() / share.sum(), rel=0.15)
    assert share[c].mean() == pytest.approx(share.mean(), rel=0.15)


def test_farthest_point_sampling_spreads_points_evenly():
    sphere = icosphere(4)
    ctx = ShapeContext(sphere)
    points = Registry.discover().create("detector", "fps", {"count": 12, "distance": "exact"}).detect(sphere, ctx)
    # 12 well-spread points on the unit sphere: nearest-neighbour angles near the icosahedron's 63.4 degrees
    cosines = sphere.vertices[points] @ sphere.vertices[points].T
    np.fill_diagonal(cosines, -1)
    nearest = np.degrees(np.arccos(cosines.max(axis=1)))
    assert nearest.min() > 45
