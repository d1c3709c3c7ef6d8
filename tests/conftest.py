"""Shared fixtures: small analytic meshes and the TOSCA subset in ../shared (skipped if absent)."""

from __future__ import annotations

import os
import sys

import pytest

os.environ.setdefault("SHRECBENCH_CACHE", os.path.join(os.path.dirname(__file__), "..", ".pytest_cache", "shrecbench"))

from shrecbench.core import read_mesh  # noqa: E402
from shrecbench.testing import icosphere, tosca_dir  # noqa: E402


@pytest.fixture(autouse=True)
def private_run_cache(tmp_path_factory, monkeypatch):
    """Each test its own run cache (finished results are shared across runs through it), so no test
    is served results another test computed; subprocesses inherit it through the environment."""
    monkeypatch.setenv("SHRECBENCH_RUN_CACHE", str(tmp_path_factory.mktemp("run-cache")))


@pytest.fixture(scope="session")
def tosca():
    path = tosca_dir()
    if path is None:
        pytest.skip("the TOSCA subset (../shared/data/tosca) is not available")
    return path


@pytest.fixture(scope="session")
def cat0(tosca):
    return read_mesh(tosca / "cat0.off")


@pytest.fixture(scope="session")
def michael1(tosca):
    return read_mesh(tosca / "michael1.off")


@pytest.fixture(scope="session")
def sphere4():
    return icosphere(4)


@pytest.fixture
def no_numba(monkeypatch):
    """numba made unimportable for one test, as on an install without it: ``import numba`` fails
    and the plugins' already imported ``compiled`` modules are forgotten."""
    monkeypatch.setitem(sys.modules, "numba", None)
    for name in [m for m in sys.modules if m.startswith("shrecbench.plugins.") and m.endswith(".compiled")]:
        package, _, attribute = name.rpartition(".")
        monkeypatch.delitem(sys.modules, name)
        if package in sys.modules:
            monkeypatch.delattr(sys.modules[package], attribute, raising=False)
