"""Benchmark: the whole reproduction (``shrecbench reproduce``), cold and warm, per stage and peak memory.

Runs ``python -m shrecbench reproduce`` in a child process on a fresh output directory with an
empty run cache of its own (cold: the data set generated from the meshes, everything computed),
then again into a *new* output directory with the same run cache (warm: the data set and every
finished unit come from the run cache by content, so only the tables, report and comparison are
rebuilt; issue 15's "same cache, nothing changed, new --out").
Prints the stage seconds of ``OUT/reproduce.json`` (dataset, evaluate, report, compare, total),
the per-unit seconds of ``OUT/results/results.csv`` summed per setting (CPU-bound work, summed
over the workers, so with ``--jobs 2`` their total is about twice the evaluate wall time), and the
peak resident memory of the whole process tree (the reproduce process and its workers, sampled
every 0.2 s from ``/proc``), and the load average before and after the cold run (keep a figure only
when the machine was idle: nothing else running).

``--tree DIR`` (repeatable) runs the same command on other source trees in the same run, e.g. a
worktree of the previous release, and prints each figure as a ratio against the first tree, so
that a change of load on the machine hits every tree alike.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_reproduce.py \
        --data /work/shared/data/tosca --nulls cat0 --jobs 2 [--settings H1,HK1] [--tree OLD_TREE]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _tree_rss(pid: int) -> int:
    """Resident bytes of ``pid`` and all its descendants (Linux ``/proc``)."""
    children: dict[int, list[int]] = defaultdict(list)
    rss: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            fields = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children[int(fields[1])].append(int(entry))
        rss[int(entry)] = int(fields[21]) * os.sysconf("SC_PAGE_SIZE")
    total, stack = 0, [pid]
    while stack:
        p = stack.pop()
        total += rss.get(p, 0)
        stack.extend(children.get(p, []))
    return total


def run(tree: Path, args: argparse.Namespace, out: Path, run_cache: Path, doc: str | None = None) -> dict:
    """One ``reproduce`` run (writing ``doc`` if given); returns its stage seconds, per-setting unit
    seconds and peak memory."""
    cmd = [sys.executable, "-m", "shrecbench", "reproduce", "-o", str(out),
           "--jobs", str(args.jobs), "--no-renderings", "--no-progress"]
    if doc:
        cmd += ["--doc", doc]
    if args.data:
        cmd += ["--data", args.data]
    if args.nulls:
        cmd += ["--nulls", args.nulls]
    if args.settings:
        cmd += ["--settings", args.settings]
    env = dict(os.environ, PYTHONPATH=str(tree), SHRECBENCH_RUN_CACHE=str(run_cache))
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        env.setdefault(var, "1")
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    peak = [0]

    def sample() -> None:
        while proc.poll() is None:
            peak[0] = max(peak[0], _tree_rss(proc.pid))
            time.sleep(0.2)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    _, err = proc.communicate()
    sampler.join()
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"reproduce failed ({proc.returncode}) on {tree}:\n{err[-3000:]}")
    stages = json.loads((out / "reproduce.json").read_text())["seconds"]
    units: dict[str, float] = defaultdict(float)
    seen: set[tuple[str, str]] = set()
    with open(out / "results" / "results.csv", newline="") as handle:
        for row in csv.DictReader(handle):
            if (row["shape"], row["setting"]) not in seen and row["seconds"]:
                seen.add((row["shape"], row["setting"]))
                units[row["setting"]] += float(row["seconds"])
    return {"wall": wall, "stages": stages, "units": dict(units), "peak_gib": peak[0] / 2**30}


def load_average() -> str:
    """The 1, 5 and 15-minute load averages (a must-show timing counts only on an idle machine)."""
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f}, {five:.2f}, {fifteen:.2f} on {os.cpu_count()} CPUs"


def show(label: str, result: dict, base: dict | None, units: bool = True) -> None:
    def ratio(value: float, ref: float | None) -> str:
        return f"  ({value / ref:.2f}x)" if ref else ""

    print(f"\n{label}: wall {result['wall']:.1f} s{ratio(result['wall'], base and base['wall'])}, "
          f"peak RSS {result['peak_gib']:.2f} GiB")
    for stage, value in result["stages"].items():
        print(f"  stage {stage:9} {value:8.1f} s{ratio(value, base and base['stages'].get(stage))}")
    for setting, value in sorted(result["units"].items(), key=lambda kv: -kv[1]) if units else ():
        print(f"  unit  {setting:9} {value:8.1f} s{ratio(value, base and base['units'].get(setting))}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", default=os.environ.get("SHRECBENCH_TOSCA", "/work/shared/data/tosca"),
                        help="TOSCA meshes ('' = the embedded default data set)")
    parser.add_argument("--nulls", default="cat0", help="comma-separated null shapes ('' = all)")
    parser.add_argument("--settings", default="", help="comma-separated settings ('' = all 14)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--tree", action="append", default=[], help="another source tree to compare (repeatable)")
    parser.add_argument("--no-warm", action="store_true", help="only the cold run")
    parser.add_argument("--keep", help="keep the output directories under this folder")
    parser.add_argument("--doc", help="the first tree's cold run also writes this results document (reproduce --doc)")
    args = parser.parse_args()
    trees = [ROOT] + [Path(t).resolve() for t in args.tree]
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench-reproduce-"))
    print(f"reproduce --data {args.data} --nulls {args.nulls or 'all'} --settings {args.settings or 'all'} "
          f"--jobs {args.jobs}; trees: {', '.join(map(str, trees))}")
    try:
        base_cold = base_warm = None
        for i, tree in enumerate(trees):
            out, run_cache = work / f"tree{i}", work / f"tree{i}-run-cache"
            for folder in (out, out.with_name(out.name + "-warm"), run_cache):
                shutil.rmtree(folder, ignore_errors=True)
            print(f"before the cold run: {load_average()}", flush=True)
            cold = run(tree, args, out, run_cache, args.doc if i == 0 else None)
            print(f"after the cold run: {load_average()}")
            show(f"[{tree}] cold", cold, base_cold)
            base_cold = base_cold or cold
            if not args.no_warm:
                warm = run(tree, args, out.with_name(out.name + "-warm"), run_cache)
                show(f"[{tree}] warm (new OUT, same run cache)", warm, base_warm, units=False)
                base_warm = base_warm or warm
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
