"""The command line: listing plugins, and bad input giving a one-line error and a non-zero exit."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from shrecbench.cli import main


def run(*args):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_list_shows_baseline_plugins_with_parameters_and_distribution():
    result = run("list", "detectors")
    assert result.exit_code == 0
    assert "random" in result.output and "fps" in result.output
    assert "count=100" in result.output
    assert "shrecbench 0.1" in result.output
    data = json.loads(run("list", "detectors", "--json").output)
    fps = next(d for d in data if d["name"] == "fps")
    assert fps["distribution"] == "shrecbench"
    assert {p["name"] for p in fps["params"]} == {"count", "distance"}


def test_plugins_reports_loaded_ones():
    data = json.loads(run("plugins", "--json").output)
    assert any(p["plugin"] == "baseline" for p in data["loaded"])


@pytest.mark.parametrize("command", [[], ["list"], ["plugins"], ["inspect"]])
def test_help_everywhere(command):
    result = run(*command, "--help")
    assert result.exit_code == 0 and "Usage" in result.output


@pytest.mark.parametrize(
    "content, name, problem",
    [
        (None, "missing.off", "no such file"),
        ("OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n", "nan.off", "NaN"),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n", "range.off", "face index out of range"),
        ("OFF\n0 0 0\n", "empty.off", "empty mesh"),
        ("solid x\n", "mesh.xyz", "unknown mesh format"),
    ],
)
def test_bad_input_is_a_clear_error_without_traceback(tmp_path, content, name, problem):
    path = tmp_path / name
    if content is not None:
        path.write_text(content)
    result = CliRunner().invoke(main, ["inspect", str(path)])
    assert result.exit_code == 2
    assert problem in result.output and str(path) in result.output
    assert "Traceback" not in result.output


def test_installed_console_script_exits_nonzero_without_traceback(tmp_path):
    import subprocess
    import sys

    result = subprocess.run(
        [sys.executable, "-m", "shrecbench", "inspect", str(tmp_path / "nope.off")], capture_output=True, text=True
    )
    assert result.returncode == 2
    assert "no such file" in result.stderr and "Traceback" not in result.stderr


def _one_line_error(result):
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error: ") and "Traceback" not in result.output
    return lines[0]


def test_a_broken_builtin_plugin_stops_every_command_with_one_line(tmp_path, monkeypatch):
    from shrecbench.core.plugin.registry import default_registry

    (tmp_path / "fake_builtin_cli.py").write_text("raise ImportError('a compiled part is missing')\n")
    info = tmp_path / "shrecbench-0.0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: shrecbench\nVersion: 0.0.1\n")
    (info / "entry_points.txt").write_text("[shrecbench]\nbroken = fake_builtin_cli\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    default_registry.cache_clear()
    try:
        for command in (["list"], ["plugins"], ["evaluate", "-d", "random", "-o", str(tmp_path / "out")]):
            line = _one_line_error(CliRunner().invoke(main, command))
            assert "built-in plugin 'broken' (fake_builtin_cli): import failed: ImportError: a compiled part is missing" in line
    finally:
        default_registry.cache_clear()


@pytest.mark.parametrize("module, body, problem", [
    ("sb_no_such_module", None, "--plugin sb_no_such_module: cannot import it (ModuleNotFoundError: No module named"),
    ("sb_raising_module", "raise RuntimeError('half-written')\n", "--plugin sb_raising_module: cannot import it (RuntimeError: half-written)"),
    ("sb_bad_register", "from shrecbench.core import hookimpl\n@hookimpl\ndef shrecbench_register_detectors(register):\n"
                        "    register('x', object, summary='', versoin='1')\n", "--plugin sb_bad_register: registration failed"),
])
def test_a_plugin_module_that_cannot_be_loaded_is_one_line_and_exit_2(tmp_path, monkeypatch, module, body, problem):
    if body is not None:
        (tmp_path / f"{module}.py").write_text(body)
    monkeypatch.syspath_prepend(str(tmp_path))
    result = CliRunner().invoke(main, ["evaluate", "-d", "random", "--plugin", module, "-o", str(tmp_path / "out")])
    assert problem in _one_line_error(result)


def test_list_shows_transformation_classes_in_their_registered_order():
    from shrecbench.core.plugin.registry import default_registry

    listed = [d["name"] for d in json.loads(run("list", "transformations", "--json").output)]
    orders = {i.name: i.facts.order for i in default_registry().infos("transformation")}
    assert listed == sorted(orders, key=lambda name: (orders[name], name))
    assert listed != sorted(listed), "the registered order is not the alphabetical one"
    text = run("list", "transformations").output
    assert [line.split()[0] for line in text.splitlines() if line.startswith("  ") and not line.startswith("   ")] == listed
