"""Topology's weld pool: the compiled A* certification against SciPy's chunked Dijkstra.

Run by hand (not a test)::

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_weld_pool.py [--data DIR] [--shapes cat0,michael1]

For each TOSCA mesh it computes the topology class's weld pool (every qualifying weld, the
surface-distance test of each corner pair included) with ``backend="numba"`` and
``backend="scipy"`` in the same process, alternating, and prints the CPU seconds of each, their
ratio, and whether the pools are identical (corners, face pairs and gaps, element by element).
The first numba call compiles (or loads the disk cache of) the kernel; it is run once untimed.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from shrecbench.core import ShapeContext, read_mesh
from shrecbench.plugins.transformations.keys import Landmarks
from shrecbench.plugins.transformations.kernels import weld_pool
from shrecbench.plugins.transformations.topology import Topology, length_unit

DEFAULT_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "tosca"


def pool_of(ctx: ShapeContext, backend: str):  # type: ignore[no-untyped-def]
    t = Topology()
    return weld_pool(ctx.mesh.vertices, ctx.mesh.faces, ctx.edges, ctx.get(Landmarks()), length_unit(ctx),
                     t.gap, t.min_ratio, t.min_distance, backend=backend)


def identical(p, q) -> bool:  # type: ignore[no-untyped-def]
    return all(np.array_equal(getattr(p, f), getattr(q, f)) for f in ("corners", "face_pairs", "gaps"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--shapes", default="cat0,michael1,victoria0")
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    ratios = []
    print(f"{'shape':<12} {'vertices':>8} {'welds':>6} {'scipy s':>8} {'numba s':>8} {'ratio':>6}  identical")
    for name in [s for s in args.shapes.split(",") if s]:
        mesh = read_mesh(args.data / f"{name}.off", report=False)
        ctx = ShapeContext(mesh)
        ctx.get(Landmarks())
        pool_of(ctx, "numba")  # compile or load the cached kernel
        seconds: dict[str, list[float]] = {"scipy": [], "numba": []}
        pools = {}
        for _ in range(args.repeats):
            for backend in ("scipy", "numba"):
                start = time.process_time()
                pools[backend] = pool_of(ctx, backend)
                seconds[backend].append(time.process_time() - start)
        slow, fast = statistics.median(seconds["scipy"]), statistics.median(seconds["numba"])
        ratios.append(slow / fast)
        print(f"{name:<12} {mesh.n_vertices:>8,} {pools['numba'].gaps.size:>6} {slow:>8.2f} {fast:>8.2f} "
              f"{slow / fast:>5.1f}x  {identical(pools['scipy'], pools['numba'])}")
    if ratios:
        print(f"median ratio {statistics.median(ratios):.1f}x")


if __name__ == "__main__":
    main()
