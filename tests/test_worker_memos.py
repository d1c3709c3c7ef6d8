"""The per-process memos of a worker's shape jobs: the run's registry and the parsed null shapes.

They must change nothing a job computes and never serve a stale or writable object: a changed file
is parsed again (keyed by its bytes, not its name or time stamp), the arrays cannot be made
writable, and a changed registry environment builds a new registry.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from shrecbench.core.bench.data.dataset import Dataset
from shrecbench.core.bench.workers import inprocess
from shrecbench.core.bench.workers.registry import build_registry, run_registry
from shrecbench.core.errors import DatasetError
from shrecbench.core.geometry import io
from shrecbench.core.geometry.io import read_mesh, write_mesh
from shrecbench.core.plugin.registry import LOAD_PLUGINS_ENV
from shrecbench.testing import icosphere


def _rewrite_keeping_stat(path, change) -> None:
    """Rewrite ``path`` through ``change(text)`` with the same size and modification time as before."""
    stat = os.stat(path)
    text = path.read_text()
    new = change(text)
    assert len(new) == len(text) and new != text
    path.write_text(new)
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns))


def _first_vertex_line(text: str) -> int:
    lines = text.splitlines(keepends=True)
    return sum(len(line) for line in lines[:2])  # after "OFF" and the counts


def test_memo_reads_the_same_arrays_read_only_and_new_meshes(tmp_path):
    io._PARSED.clear()
    path = tmp_path / "a.off"
    write_mesh(icosphere(2), path)
    first, second = read_mesh(path, memo=True), read_mesh(path, memo=True)
    plain = read_mesh(path)
    assert first is not second
    assert second.vertices is first.vertices  # not parsed again
    np.testing.assert_array_equal(first.vertices, plain.vertices)
    np.testing.assert_array_equal(first.faces, plain.faces)
    assert first.content_hash == plain.content_hash
    for array in (first.vertices, first.faces):
        with pytest.raises(ValueError):
            array.setflags(write=True)
        with pytest.raises(ValueError):
            array[0] = 0


def test_memo_never_serves_a_changed_file(tmp_path):
    io._PARSED.clear()
    path = tmp_path / "a.off"
    write_mesh(icosphere(2), path)
    before = read_mesh(path, memo=True)
    start = _first_vertex_line(path.read_text())

    def flip_first_digit(text: str) -> str:
        i = next(i for i in range(start, len(text)) if text[i] in "123456789")
        return text[:i] + ("2" if text[i] == "1" else "1") + text[i + 1:]

    _rewrite_keeping_stat(path, flip_first_digit)
    after = read_mesh(path, memo=True)
    assert after.vertices is not before.vertices
    np.testing.assert_array_equal(after.vertices, read_mesh(path).vertices)
    assert not np.array_equal(after.vertices, before.vertices)


def test_memo_is_bounded(tmp_path):
    io._PARSED.clear()
    for i in range(io._PARSED_SIZE + 3):
        path = tmp_path / f"m{i}.off"
        write_mesh(icosphere(1, radius=1.0 + i), path)
        read_mesh(path, memo=True)
    assert len(io._PARSED) == io._PARSED_SIZE


def test_a_null_altered_after_a_memoized_read_is_refused(tmp_path, sphere_dataset):
    root = sphere_dataset(tmp_path / "data", classes=("noise",), strengths=(1,))
    dataset = Dataset.open(root)
    mesh = dataset.load_null("ball")
    assert mesh.content_hash == dataset.nulls["ball"].hash
    path = dataset.null_path("ball")
    start = _first_vertex_line(path.read_text())

    def change(text: str) -> str:
        i = next(i for i in range(start, len(text)) if text[i] in "123456789")
        return text[:i] + ("2" if text[i] == "1" else "1") + text[i + 1:]

    _rewrite_keeping_stat(path, change)
    with pytest.raises(DatasetError, match="differs from the manifest"):
        dataset.load_null("ball")


def test_run_registry_is_kept_per_run_and_rebuilt_when_its_inputs_change(monkeypatch):
    first = run_registry((), "/runs/a")
    assert run_registry((), "/runs/a") is first
    other_run = run_registry((), "/runs/b")
    assert other_run is not first
    monkeypatch.setenv(LOAD_PLUGINS_ENV, "")
    assert run_registry((), "/runs/b") is not other_run
    assert sorted(run_registry((), "/runs/b").names("detector")) == []  # no plugin loaded: what the variable says
    monkeypatch.delenv(LOAD_PLUGINS_ENV)
    rebuilt = run_registry((), "/runs/b")
    assert sorted(rebuilt.names("detector")) == sorted(build_registry().names("detector"))


def test_run_registry_follows_an_in_process_plugin_replaced():
    from shrecbench.core.plugin.hookspecs import hookimpl

    def plugin(detector: str) -> object:
        class Local:
            @hookimpl
            def shrecbench_register_detectors(self, register):
                register(detector, lambda: None, version="1", summary="a test detector")

        return Local()

    try:
        inprocess.add(plugin("memo-a"), "memo_plugin", {("detector", "memo-a")})
        first = run_registry(("memo_plugin",), "/runs/c")
        assert "memo-a" in first.names("detector")
        assert run_registry(("memo_plugin",), "/runs/c") is first
        inprocess.add(plugin("memo-b"), "memo_plugin", {("detector", "memo-b")})
        second = run_registry(("memo_plugin",), "/runs/c")
        assert "memo-b" in second.names("detector") and "memo-a" not in second.names("detector")
    finally:
        inprocess.remove("memo_plugin")
