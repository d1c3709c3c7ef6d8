"""Benchmark: one whole shape job as a worker process runs it, with and without the per-process memos.

A worker runs many shape jobs of the same null shapes. Before each job paid, outside its units, the
registry build (entry-point metadata, pluggy registration) and the parse of the null shape's file;
now :func:`~shrecbench.core.bench.workers.registry.run_registry` keeps the run's registry and
:func:`~shrecbench.core.geometry.io.read_mesh` (``memo=True``, for null shapes) the parsed arrays,
keyed by the file's SHA-256. ``old`` clears both memos before each job (what every job paid before),
``new`` keeps them warm (every job after a worker's first). Both run the same jobs in alternating
order in this one process, so the ratios hold under load; the unit records' scores are compared.

    python benchmarks/bench_shape_job.py --data DIR --detector H1 --descriptor DHK3 --rounds 3

The null outputs are computed first by an ordinary ``evaluate`` (into temporary directories).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import tempfile
import time
from typing import Any

from shrecbench.core.bench.run import work
from shrecbench.core.bench.run.jobs import ShapeJob
from shrecbench.core.bench.run.runner import evaluate_options
from shrecbench.core.bench.workers import registry as registry_module
from shrecbench.core.bench.workers.executors import InlineExecutor
from shrecbench.core.geometry import io


class _Recording(InlineExecutor):
    """Runs jobs in this process and keeps the shape jobs, to run them again."""

    def __init__(self) -> None:
        self.jobs: list[ShapeJob] = []

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Any:
        if fn is work.run_shape_job:
            self.jobs.append(args[0])
        return super().submit(fn, *args, **kwargs)


def _clear() -> None:
    registry_module._LAST.clear()
    io._PARSED.clear()


def run_job(job: ShapeJob, cold: bool) -> tuple[float, float, dict[str, Any]]:
    """(setup seconds before the first unit, whole job seconds, scores by setting), process time."""
    if cold:
        _clear()
    first: list[float] = []
    announce = work.announce
    work.announce = lambda *a: first.append(time.process_time()) if not first else None  # type: ignore[assignment]
    try:
        start = time.process_time()
        records = work.run_shape_job(job)
        total = time.process_time() - start
    finally:
        work.announce = announce  # type: ignore[assignment]
    scores = {r["setting"]: {m: v["values"] for m, v in r["metrics"].items()} for r in records}
    return first[0] - start, total, scores


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True, help="data set directory")
    parser.add_argument("--detector", action="append", default=None, help="settings [default: H1, H3, SP3]")
    parser.add_argument("--descriptor", action="append", default=[])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    detectors = args.detector or ["H1", "H3", "SP3"]
    tmp = tempfile.mkdtemp(prefix="bench-shape-job-")
    os.environ["SHRECBENCH_CACHE"] = os.path.join(tmp, "cache")
    try:
        recording = _Recording()
        evaluate_options(detectors, args.descriptor, data=args.data, out=os.path.join(tmp, "out"), jobs=1,
                         isolate=False, progress=False, executor=recording)
        print(f"settings: {detectors + args.descriptor}; {len(recording.jobs)} shape jobs; "
              f"load average {os.getloadavg()}")
        setup: dict[str, list[float]] = {"old": [], "new": []}
        per_job: dict[tuple[str, str], list[float]] = {}
        whole: dict[str, list[float]] = {"old": [], "new": []}
        first_scores: dict[str, Any] = {}
        run_job(recording.jobs[0], cold=False)  # warm the memos and the imports
        for round_ in range(args.rounds):
            for config in ("old", "new") if round_ % 2 == 0 else ("new", "old"):
                s_sum = w_sum = 0.0
                for job in recording.jobs:
                    s, w, scores = run_job(job, cold=config == "old")
                    s_sum, w_sum = s_sum + s, w_sum + w
                    per_job.setdefault((job.shape, config), []).append(s)
                    reference = first_scores.setdefault(job.shape, scores)
                    if reference != scores:
                        raise SystemExit(f"{job.shape}: the scores differ between runs")
                setup[config].append(s_sum)
                whole[config].append(w_sum)
                print(f"round {round_ + 1}: {config}: setup {s_sum:6.3f} s, whole jobs {w_sum:7.3f} s")
        ratio_setup = [a / b for a, b in zip(setup["old"], setup["new"])]
        ratio_whole = [a / b for a, b in zip(whole["old"], whole["new"])]
        for job in recording.jobs:
            old, new = (statistics.median(per_job[(job.shape, c)]) for c in ("old", "new"))
            print(f"  {job.shape}: setup old {old:.3f} s, new {new:.3f} s, old/new {old / new:.2f}x")
        n = len(recording.jobs)
        print(f"setup per job: old {statistics.median(setup['old']) / n:.3f} s, new "
              f"{statistics.median(setup['new']) / n:.3f} s; median old/new {statistics.median(ratio_setup):.2f}x")
        print(f"whole job: median old/new {statistics.median(ratio_whole):.3f}x (rounds: "
              + ", ".join(f"{r:.3f}" for r in ratio_whole) + "); scores equal in every round")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
