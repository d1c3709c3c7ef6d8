"""The run's job order (:mod:`shrecbench.core.bench.run.schedule`): largest estimated work first."""

from __future__ import annotations

import heapq
from types import SimpleNamespace

import pytest

from shrecbench.core.bench.run.specs import MethodSpec
from shrecbench.core.bench.run.jobs import NullJob, ShapeJob
from shrecbench.core.bench.run.schedule import DEFAULT_WEIGHT, job_cost, longest_first, setting_weight


def _plan(sizes: dict[str, tuple[str, int]], nulls: dict[str, int], methods: tuple[MethodSpec, ...]):
    dataset = SimpleNamespace(
        shapes=[SimpleNamespace(id=s, null=n, n_vertices=v) for s, (n, v) in sizes.items()],
        nulls={n: SimpleNamespace(n_vertices=v) for n, v in nulls.items()},
    )
    return SimpleNamespace(
        dataset=dataset,
        null_jobs=[NullJob(None, n, methods) for n in nulls],  # type: ignore[arg-type]
        shape_jobs=[ShapeJob(None, s, methods) for s in sizes],  # type: ignore[arg-type]
    )


def _makespan(durations: list[float], workers: int = 2) -> float:
    """When the last of ``workers`` FIFO workers finishes ``durations`` handed out in order."""
    free = [0.0] * workers
    for d in durations:
        heapq.heappush(free, heapq.heappop(free) + d)
    return max(free)


def test_weights_and_cost() -> None:
    hk1, h1 = MethodSpec.of("detector", "HK1"), MethodSpec.of("detector", "H1")
    assert setting_weight("HK1") > setting_weight("SP1") > setting_weight("H1")
    assert setting_weight("no-such-method") == DEFAULT_WEIGHT
    assert job_cost(2000, (hk1, h1)) == 2 * job_cost(1000, (hk1, h1))
    assert job_cost(1000, (hk1,)) > job_cost(1000, (h1,))
    assert job_cost(0, (h1,)) > 0


def test_longest_first_orders_nulls_and_shapes() -> None:
    methods = (MethodSpec.of("detector", "H1"),)
    sizes = {
        "a.x.1": ("a", 1000),
        "a.x.2": ("a", 5000),
        "b.x.1": ("b", 3000),
        "b.x.2": ("b", 3000),
        "c.x.1": ("c", 200),
    }
    plan = _plan(sizes, {"a": 1000, "b": 3000, "c": 200}, methods)
    longest_first(plan)
    assert [j.null for j in plan.null_jobs] == ["b", "a", "c"]  # 9,000 > 7,000 > 400 vertices in all
    assert [j.shape for j in plan.shape_jobs] == ["a.x.2", "b.x.1", "b.x.2", "a.x.1", "c.x.1"]  # stable ties


def test_longest_first_weighs_the_settings_left_to_run() -> None:
    """On a resumed run a shape may have only cheap settings left: it goes after a smaller shape
    that still needs HK1."""
    cheap, heavy = (MethodSpec.of("detector", "H1"),), (MethodSpec.of("detector", "HK1"),)
    dataset = SimpleNamespace(
        shapes=[
            SimpleNamespace(id="big", null="a", n_vertices=10_000),
            SimpleNamespace(id="small", null="a", n_vertices=5_000),
        ],
        nulls={"a": SimpleNamespace(n_vertices=5_000)},
    )
    plan = SimpleNamespace(
        dataset=dataset, null_jobs=[], shape_jobs=[ShapeJob(None, "big", cheap), ShapeJob(None, "small", heavy)]
    )  # type: ignore[arg-type]
    longest_first(plan)
    assert [j.shape for j in plan.shape_jobs] == ["small", "big"]


def test_longest_first_shortens_the_two_worker_tail() -> None:
    """With durations proportional to the estimate, a large shape planned last keeps one worker
    busy alone in the planned order (10,000 units); largest first, the other worker takes the
    small shapes meanwhile (8,000)."""
    methods = (MethodSpec.of("detector", "SP1"),)
    sizes = {f"s{i}": ("n", v) for i, v in enumerate([1000, 1000, 1000, 1000, 8000])}
    plan = _plan(sizes, {"n": 1000}, methods)
    before = [job_cost(sizes[j.shape][1], methods) for j in plan.shape_jobs]
    longest_first(plan)
    after = [job_cost(sizes[j.shape][1], methods) for j in plan.shape_jobs]
    assert sorted(after, reverse=True) == after
    assert _makespan(before) == pytest.approx(10_000 * setting_weight("SP1"))
    assert _makespan(after) == pytest.approx(8_000 * setting_weight("SP1"))


def _costs_file() -> dict[str, float]:
    """The weights, read from the package's CSV here (not through the module under test)."""
    from pathlib import Path

    import shrecbench.core.bench as bench

    lines = (Path(bench.__file__).parent / "run" / "setting-costs.csv").read_text().splitlines()
    return {name: float(value) for name, value in (line.split(",") for line in lines[1:] if line and line[0] != "#"
                                                   and not line.startswith("setting,"))}


def test_the_run_estimate_counts_units_and_scales_the_measured_costs() -> None:
    from shrecbench.core.bench.run.schedule import COSTS_VERTICES, run_estimate

    costs = _costs_file()
    methods = (MethodSpec.of("detector", "HK1"), MethodSpec.of("detector", "H1"))
    big = 2 * COSTS_VERTICES  # twice a TOSCA shape's size: twice its cost
    sizes = {f"s{i}": ("a" if i < 20 else "b", big) for i in range(40)}
    plan = _plan(sizes, {"a": big, "b": big}, methods)
    plan.units = [None] * 86  # 40 shapes x 2 settings to compute, 6 units already done
    seconds = 2 * 42 * (costs["HK1"] + costs["H1"]) / 2  # 40 shape jobs and 2 null jobs, on 2 workers
    assert 90 < seconds < 3000  # the minutes branch
    line = run_estimate(plan, workers=2)
    assert line.startswith("86 units (shape x setting), 6 already done, 80 to compute: ")
    assert f"about {seconds / 60:.0f} min on 2 worker(s)" in line, (line, seconds)
    small = _plan({"s0": ("a", 1000)}, {"a": 1000}, methods)
    small.units = [None] * 2
    assert run_estimate(small).endswith("under a minute on 1 worker(s) (estimate from the settings' costs)")
    small.shape_jobs, small.units = [], [None] * 2
    assert run_estimate(small) == "2 units (shape x setting), 2 already done, 0 to compute"


def test_the_run_estimate_names_the_settings_it_has_no_cost_for() -> None:
    """A setting outside the cost table is counted at the default weight, and the line says so."""
    from shrecbench.core.bench.run.schedule import run_estimate

    methods = (MethodSpec.of("detector", "H1"), MethodSpec.of("detector", "random"))
    plan = _plan({"s0": ("a", 1000)}, {"a": 1000}, methods)
    plan.units = [None] * 4
    line = run_estimate(plan)
    assert "no measured cost for random, each counted as 0.75 s a shape" in line
    assert "H1" not in line.split("no measured cost for")[1]
    known = _plan({"s0": ("a", 1000)}, {"a": 1000}, methods[:1])
    known.units = [None] * 2
    assert "no measured cost" not in run_estimate(known)

