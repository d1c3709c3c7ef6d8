"""Core benchmark: loading, Laplacian assembly and 100 eigenpairs, each against a plain baseline.

Run by hand (not a test)::

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_core.py [--mesh PATH] [--repeats N]

On one mesh (default ``../shared/data/tosca/michael1.off``) it times, alternating ours and the
baseline in the same process and reporting medians over ``--repeats`` runs:

* loading: ``shrecbench.core.geometry.io.read_mesh`` vs ``trimesh.load(path, process=False)``;
* Laplacian assembly: cotangent stiffness + lumped mass (``shrecbench.core.geometry.laplacian``)
  vs libigl's ``igl.cotmatrix`` + ``igl.massmatrix`` (barycentric);
* k eigenpairs (default 100): ``spectrum.laplacian_eigenpairs`` vs
  ``scipy.sparse.linalg.eigsh(L, k, M, sigma=-0.01)`` with no other tuning, on the same matrices.

It prints the speed-up ratios against the goals (loading >= 5x, eigenpairs >= 2x), the largest
relative eigenvalue difference against the baseline (goal <= 1e-8), the largest principal-angle
sine between the two eigenvector subspaces, and the peak memory of each step: the tracemalloc peak
(numpy buffers) and the peak resident set growth (VmHWM, which also sees C allocations such as
the sparse factorizations; reset before each step through ``/proc/self/clear_refs``).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from shrecbench.core.geometry import laplacian, spectrum
from shrecbench.core.geometry.io import read_mesh

DEFAULT_MESH = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "tosca" / "michael1.off"


def _hwm_kib() -> int | None:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except OSError:
        pass
    return None


def _reset_hwm() -> bool:
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return True
    except OSError:
        return False


def _rss_kib() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


class Step:
    """Timings and peak memory of one function over repeated runs."""

    def __init__(self, name: str, fn: Callable[[], object]):
        self.name, self.fn = name, fn
        self.seconds: list[float] = []
        self.traced_mib = 0.0
        self.rss_mib: float | None = None
        self.result: object = None

    def run(self, measure_memory: bool) -> None:
        if measure_memory:
            self.result = None
            reset = _reset_hwm()
            before = _rss_kib()
            tracemalloc.start()
            start = time.perf_counter()
            self.result = self.fn()
            self.seconds.append(time.perf_counter() - start)
            self.traced_mib = tracemalloc.get_traced_memory()[1] / 2**20
            tracemalloc.stop()
            hwm = _hwm_kib()
            if reset and hwm is not None:
                self.rss_mib = (hwm - before) / 1024
        else:
            start = time.perf_counter()
            self.result = self.fn()
            self.seconds.append(time.perf_counter() - start)

    @property
    def median(self) -> float:
        return statistics.median(self.seconds)


def compare(steps: list[Step], repeats: int) -> None:
    """Run the steps in turn, rotating their order each round; a first round also measures memory.

    tracemalloc slows Python-level allocation, so the memory round is not timed into the medians.
    """
    for step in steps:
        step.run(measure_memory=True)
        step.seconds.clear()
    for i in range(repeats):
        for step in steps[i % len(steps):] + steps[:i % len(steps)]:
            step.run(measure_memory=False)


def _mem(step: Step) -> str:
    rss = "n/a" if step.rss_mib is None else f"{step.rss_mib:7.1f}"
    return f"peak traced {step.traced_mib:7.1f} MiB, peak RSS growth {rss} MiB"


def report(title: str, ours: Step, base: Step, goal: float | None) -> float:
    """Print both steps; the speed-up is the ratio of the medians (and, for drift, the median of
    the ratios of the runs made back to back)."""
    ratio = base.median / ours.median
    paired = statistics.median(b / o for o, b in zip(ours.seconds, base.seconds))
    goal_text = "" if goal is None else f"   goal >= {goal:g}x: {'met' if ratio >= goal else 'NOT met'}"
    print(f"\n{title}")
    for step in (ours, base):
        runs = ", ".join(f"{s:.3f}" for s in step.seconds)
        print(f"  {step.name:<44} median {step.median:8.3f} s  (runs: {runs})")
        print(f"  {'':<44} {_mem(step)}")
    print(f"  speed-up {ratio:.2f}x (median of back-to-back ratios {paired:.2f}x){goal_text}")
    return ratio


def subspace_sine(x: np.ndarray, y: np.ndarray, mass: sp.spmatrix) -> float:
    """Largest principal-angle sine between the M-orthonormal column spaces of ``x`` and ``y``."""
    cosines = np.linalg.svd(x.T @ (mass @ y), compute_uv=False)
    return float(np.sqrt(max(0.0, 1.0 - cosines.min() ** 2)))


def sweep(stiffness: sp.spmatrix, mass: sp.spmatrix, k: int, repeats: int) -> None:
    """Median time, basis size and solves of the block method for each block size and power."""
    configs = [(b, p) for b in (4, 8, 16) for p in (1, 2, 3)]
    steps, work = [], {}
    for b, p in configs:
        def run(b: int = b, p: int = p) -> object:
            info: dict = {}
            result = spectrum.laplacian_eigenpairs(stiffness, mass, k, block_size=b, power=p, stats=info)
            work[b, p] = info
            return result
        steps.append(Step(f"block_size={b} power={p}", run))
    for i in range(repeats):
        for step in steps[i % len(steps):] + steps[:i % len(steps)]:
            step.run(measure_memory=False)
    print(f"\nblock method sweep ({repeats} rounds, rotating order)")
    for (b, p), step in zip(configs, steps):
        info = work[b, p]
        print(f"  {step.name:<22} median {step.median:7.3f} s  basis {info['basis']:4d}  solves {info['solves']:5d}"
              f"  (last run: factor {info['seconds_factor']:.2f} s, solves {info['seconds_solves']:.2f} s,"
              f" rest {info['seconds_lanczos_rest']:.2f} s)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mesh", type=Path, default=DEFAULT_MESH)
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of each step (median reported)")
    parser.add_argument("--load-repeats", type=int, default=7, help="timed runs of the fast steps")
    parser.add_argument("-k", type=int, default=100, help="eigenpairs")
    parser.add_argument("--arpack", action="store_true",
                        help="also time ARPACK with the reused Cholesky factorization (method='arpack')")
    parser.add_argument("--sweep", action="store_true",
                        help="also time the block method over block sizes 4, 8, 16 and powers 1, 2, 3")
    parser.add_argument("--steps", default="load,assembly,eigen", help="comma-separated subset of load,assembly,eigen")
    args = parser.parse_args(argv)
    steps = set(args.steps.split(","))
    import igl
    import threadpoolctl
    import trimesh

    path = args.mesh
    print(f"mesh {path}")
    pools = ", ".join(f"{p['internal_api']} {p['num_threads']} threads" for p in threadpoolctl.threadpool_info())
    print(f"BLAS: {pools}; Python {sys.version.split()[0]}, numpy {np.__version__}")

    ours = Step("shrecbench read_mesh", lambda: read_mesh(path, report=False))
    base = Step("trimesh.load(path, process=False)", lambda: trimesh.load(path, process=False))
    loading = assembly = eigen = float("nan")
    if "load" in steps:
        compare([ours, base], args.load_repeats)
        loading = report("loading", ours, base, 5.0)
    mesh = read_mesh(path, report=False)
    print(f"\n{mesh.n_vertices} vertices, {mesh.n_faces} faces")

    v, f = mesh.vertices, mesh.faces
    ours = Step("cotangent_stiffness + lumped_mass", lambda: (laplacian.cotangent_stiffness(v, f), laplacian.lumped_mass(v, f)))
    base = Step(
        "igl.cotmatrix + igl.massmatrix (barycentric)",
        lambda: (igl.cotmatrix(v, f), igl.massmatrix(v, f, igl.MASSMATRIX_TYPE_BARYCENTRIC)),
    )
    if "assembly" in steps:
        compare([ours, base], args.load_repeats)
        ref_s, ref_m = base.result
        stiffness, mass = ours.result
        print(f"\n  max |ours - igl|: stiffness {abs(stiffness + ref_s).max():.1e} (of {abs(ref_s).max():.1e}), "
              f"mass {abs(mass - ref_m).max():.1e} (of {ref_m.max():.1e})")
        assembly = report("Laplacian assembly", ours, base, None)
    if "eigen" not in steps:
        return 0
    stiffness, mass = laplacian.cotangent_stiffness(v, f), laplacian.lumped_mass(v, f)

    k = args.k
    stats: dict = {}
    ours = Step(f"laplacian_eigenpairs(S, M, {k})", lambda: spectrum.laplacian_eigenpairs(stiffness, mass, k, stats=stats))
    base = Step(f"eigsh(S, {k}, M, sigma=-0.01)", lambda: sla.eigsh(stiffness, k, mass, sigma=-0.01))
    arpack = Step(
        "laplacian_eigenpairs(..., method='arpack')",
        lambda: spectrum.laplacian_eigenpairs(stiffness, mass, k, method="arpack"),
    )
    compare([ours, base, arpack] if args.arpack else [ours, base], args.repeats)
    values, vectors = ours.result
    ref_values, ref_vectors = base.result
    order = np.argsort(ref_values)
    ref_values, ref_vectors = ref_values[order], ref_vectors[:, order]
    scale = ref_values[-1]
    nonzero = ref_values > 1e-10 * scale
    relative = np.abs(values[nonzero] - ref_values[nonzero]) / ref_values[nonzero]
    null_diff = np.abs(values[~nonzero] - ref_values[~nonzero]).max(initial=0.0) / scale
    gram = vectors.T @ (mass @ vectors)
    print(f"\n  solver work: {stats}")
    print(f"  eigenvalues {ref_values[0]:.3e} .. {ref_values[-1]:.3e}")
    print(f"  max relative eigenvalue difference (nonzero eigenvalues): {relative.max():.2e}   goal <= 1e-8: "
          f"{'met' if relative.max() <= 1e-8 else 'NOT met'}")
    print(f"  zero eigenvalue(s): |ours - eigsh| / lambda_k = {null_diff:.1e}")
    inner = max(1, k - 10)
    print(f"  eigenvector subspaces (first {inner} pairs in {k}): largest principal-angle sine "
          f"{subspace_sine(vectors[:, :inner], ref_vectors, mass):.1e}")
    print(f"  M-orthonormality |phi^T M phi - I|_max: {np.abs(gram - np.eye(k)).max():.1e}")
    eigen = report(f"{k} eigenpairs", ours, base, 2.0)
    if args.arpack:
        report(f"{k} eigenpairs, ARPACK with the reused Cholesky factorization", arpack, base, None)

    if args.sweep:
        sweep(stiffness, mass, k, args.repeats)
    done = [f"{name} {ratio:.2f}x" for name, ratio in (("loading", loading), ("assembly", assembly), ("eigenpairs", eigen))
            if not np.isnan(ratio)]
    print(f"\nsummary: {', '.join(done)} (max relative eigenvalue difference {relative.max():.1e})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
