"""Benchmark: batched Harris 3D (H1) on michael1 against a per-vertex loop of the same maths.

The loop grows each vertex's adaptive rings by breadth-first search, runs PCA with ``eigh``, fits
the quadric with ``lstsq`` (coordinates scaled by the neighbourhood radius, truncated where the
layout is degenerate, as the kernels do) and evaluates the same closed-form structure tensor, one
vertex at a time, on a random subset (5,000 vertices by default); its time is extrapolated per vertex and
compared with the batched detector on the whole mesh, measured in the same run. The batched time
is cold: a fresh shape context, so it includes building the edges and adjacency; the loop is
given the adjacency for free. The two responses are compared on the subset. Times are given as
wall clock and as this process's CPU time (single-threaded BLAS: the CPU time is what the work
costs when the machine's cores are shared with other jobs).

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_harris3d.py [--subset N] [--repeat R]

H1's adaptive rings and moments come from the numba kernel when numba is installed (its compile
or cache load is timed separately, before the runs), or from the scipy fallback with
``--backend scipy``.

``--stages`` instead times H1's stages on the shape (CPU, median of ``--repeat`` runs each): a
fresh context's edges and adjacency, the adaptive rings and moments by both backends (with the
peak memory each allocates, tracemalloc, separate runs) and how far apart they are, and the fits.

``--repeatability POSE`` instead prints a quick sanity check of H1-3 (not the benchmark's
protocol): the symmetric repeatability (geodesic ball R = 5, identity correspondence) between the
shape and one of its poses, and between the shape and a copy with isotropic Gaussian vertex noise
of ``--noise`` units.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp

from shrecbench.core import ShapeContext, default_registry, read_mesh
from shrecbench.plugins.harris3d import kernels
from shrecbench.testing import tosca_dir


def loop_response(vertices, indptr, indices, vertex, delta, max_k, harris_k):
    """H1's response of one vertex, straightforwardly (the reference of the benchmark)."""
    x = vertices[vertex]
    members, frontier, rho = [vertex], [vertex], 0
    seen = {vertex}
    for hop in range(1, max_k + 1):
        ring = []
        for v in frontier:
            for w in indices[indptr[v] : indptr[v + 1]]:
                if w not in seen:
                    seen.add(w)
                    ring.append(w)
        if not ring:
            break
        rho = hop
        members += ring
        if np.linalg.norm(vertices[ring] - x, axis=1).max() >= delta:
            break
        frontier = ring
    if len(members) < kernels.MIN_POINTS:
        return -np.inf
    points = vertices[members]
    _, vectors = np.linalg.eigh(np.cov(points.T, bias=True))
    radius = np.linalg.norm(points - x, axis=1).max()
    u, v, z = ((points - x) @ np.stack([vectors[:, 2], vectors[:, 1], vectors[:, 0]]).T).T / radius
    design = np.column_stack([u * u, u * v, v * v, u, v, np.ones_like(u)])
    fit = np.linalg.lstsq(design, z, rcond=None)[0]
    if np.abs(fit).max() > kernels.MAX_COEFFICIENT:  # a degenerate layout: truncated least squares
        fit = np.linalg.lstsq(design, z, rcond=np.sqrt(kernels.TRUNCATION))[0]
    a, b, c, d, e = fit[0] / radius, fit[1] / radius, fit[2] / radius, fit[3], fit[4]
    s2 = (delta / max(rho, 1)) ** 2
    A = d * d + s2 * (4 * a * a + b * b)
    B = e * e + s2 * (b * b + 4 * c * c)
    C = d * e + 2 * s2 * b * (a + c)
    return A * B - C * C - harris_k * (A + B) ** 2


def timed(work: Callable[[], Any]) -> tuple[Any, float, float]:
    """``work()``, its wall-clock seconds and its CPU seconds."""
    wall, cpu = time.perf_counter(), time.process_time()
    result = work()
    return result, time.perf_counter() - wall, time.process_time() - cpu


def repeatability(null, other, settings, radius=5.0) -> dict[str, float]:
    """(rep(Y, X) + rep(X, Y)) / 2 in percent, for shapes with the same vertices (identity map)."""
    registry, result = default_registry(), {}
    x_ctx, y_ctx = ShapeContext(null), ShapeContext(other)
    for name in settings:
        detector = registry.create("detector", name)
        fx, fy = detector.detect(null, x_ctx), detector.detect(other, y_ctx)
        dx = x_ctx.geodesic_distance(fx, max_distance=radius, memo=False)
        dy = y_ctx.geodesic_distance(fy, max_distance=radius, memo=False)
        result[name] = 50.0 * (np.mean(dx[fy] <= radius) + np.mean(dy[fx] <= radius))
    return result


def peak_megabytes(work: Callable[[], Any]) -> float:
    tracemalloc.start()
    work()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2**20


def stages(mesh, detector, repeat: int) -> None:
    """Time H1's stages on a cold context and compare the two moment backends."""
    def median_cpu(work: Callable[[], Any]) -> tuple[Any, float]:
        runs = [timed(work) for _ in range(repeat)]
        return runs[-1][0], statistics.median(cpu for _, _, cpu in runs)

    _, t_adjacency = median_cpu(lambda: ShapeContext(mesh).adjacency)
    ctx = ShapeContext(mesh)
    adjacency, vertices = ctx.adjacency, mesh.vertices
    delta, max_k = detector.delta * ctx.bbox_diagonal, detector.max_rings
    grown, t_fast = median_cpu(lambda: kernels.grow_neighbourhoods(adjacency, vertices, delta, max_k, "numba"))
    fallback, t_slow = median_cpu(lambda: kernels.grow_neighbourhoods(adjacency, vertices, delta, max_k, "scipy"))
    fast, rho, slow, rho_slow = grown.moments, grown.rho, fallback.moments, fallback.rho
    fits, t_fit = median_cpu(lambda: kernels.fit_quadrics(fast))
    sigma = delta / np.maximum(rho, 1)

    def response(moments):
        a, b, c = kernels.structure_tensor(kernels.fit_quadrics(moments).coefficients, sigma)
        values = kernels.harris_response(a, b, c, detector.harris_k)
        return np.where(moments.count >= kernels.MIN_POINTS, values, -np.inf)

    reference = response(slow)
    scale = np.abs(reference[np.isfinite(reference)]).max()
    degrees = np.array([sum(e) for e in kernels._MONOMIALS])
    moment_scale = slow.count[:, None] * slow.radius[:, None] ** degrees
    print(f"{mesh.name}: {mesh.n_vertices} vertices, {int(slow.count.sum())} neighbourhood entries "
          f"(delta {detector.delta} of the diagonal); CPU seconds, median of {repeat}")
    print(f"  edges and adjacency of a fresh context: {t_adjacency:.2f} s")
    for label, seconds, backend in (("compiled breadth-first pass (numba, used)", t_fast, "numba"),
                                    ("sparse-product rings, entry sums (scipy fallback)", t_slow, "scipy")):
        memory = peak_megabytes(lambda backend=backend: kernels.grow_neighbourhoods(adjacency, vertices, delta, max_k,
                                                                                   backend))
        print(f"  adaptive rings and moments, {label}: {seconds:.2f} s, peak {memory:.0f} MB allocated")
    moment_error = (np.abs(fast.sums - slow.sums) / np.where(moment_scale > 0, moment_scale, 1)).max()
    same = np.array_equal(rho, rho_slow) and np.array_equal(fast.count, slow.count)
    finite = np.isfinite(reference)
    response_error = np.abs(response(fast)[finite] - reference[finite]).max() / scale
    print(f"  the backends: same rho and counts {same}; moments differ by {moment_error:.1e} of count r^degree, "
          f"responses by {response_error:.1e} of the largest")
    print(f"  PCA frames and quadric fits: {t_fit:.2f} s ({int(fits.valid.sum())} vertices with a fit)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shape", default="michael1")
    parser.add_argument("--subset", type=int, default=5000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--delta", type=float, default=None, help="override H1's delta (fraction of the diagonal)")
    parser.add_argument("--repeatability", metavar="POSE", default=None, help="run the repeatability check instead")
    parser.add_argument("--noise", type=float, default=0.2, help="noise std (mesh units) of the repeatability check")
    parser.add_argument("--stages", action="store_true", help="time H1's stages and the ways of summing its moments")
    parser.add_argument("--backend", choices=("auto", "scipy"), default="auto",
                        help="scipy: H1's adaptive moments by the sparse-product fallback even when numba is installed")
    args = parser.parse_args()
    if args.backend == "scipy":
        sys.modules["numba"] = None  # as without numba: the plugin falls back
    # numba compiles (or loads from its disk cache) the kernel on first use: outside the timings
    start = time.perf_counter()
    if kernels._compiled("auto") is not None:  # an edge, with the index types of a mesh's adjacency
        edge = sp.csr_matrix(np.array([[0, 1], [1, 0]]))
        kernels.grow_neighbourhoods(edge, np.eye(2, 3), 0.5, 1)
        print(f"adaptive moments: numba, compile or cache load {time.perf_counter() - start:.2f} s wall "
              "(excluded from the timings)")
    else:
        print("adaptive moments: scipy fallback")

    if args.repeatability:
        null = read_mesh(tosca_dir() / f"{args.shape}.off")
        pose = read_mesh(tosca_dir() / f"{args.repeatability}.off")
        noise = np.random.default_rng(args.seed).normal(scale=args.noise, size=null.vertices.shape)
        noisy = null.with_vertices(null.vertices + noise, name=f"{args.shape}+noise")
        for label, other in ((args.repeatability, pose), (f"noise {args.noise}", noisy)):
            scores = repeatability(null, other, ("H1", "H2", "H3"))
            print(f"{args.shape} vs {label}: " + ", ".join(f"{k} {v:.1f}%" for k, v in scores.items()))
        return

    mesh = read_mesh(tosca_dir() / f"{args.shape}.off")
    n = mesh.n_vertices
    registry = default_registry()
    detector = registry.create("detector", "H1", {} if args.delta is None else {"delta": args.delta})
    if args.stages:
        stages(mesh, detector, args.repeat)
        return
    print(f"{args.shape}: {n} vertices; H1 = adaptive, delta {detector.delta} of the diagonal, "
          f"fraction {detector.fraction}")

    batched, points = [], None
    for _ in range(args.repeat):
        ctx = ShapeContext(mesh)
        points, wall, cpu = timed(lambda ctx=ctx: detector.detect(mesh, ctx))
        batched.append((wall, cpu))
    response = detector.response(mesh, ctx)
    for name in ("H2", "H3"):
        other = registry.create("detector", name)
        fresh = ShapeContext(mesh)
        found, wall, cpu = timed(lambda other=other, fresh=fresh: other.detect(mesh, fresh))
        print(f"{name}: {wall:.2f} s wall, {cpu:.2f} s CPU, cold; {found.size} points")

    adjacency = ShapeContext(mesh).adjacency.tocsr()
    indptr, indices = adjacency.indptr, adjacency.indices
    delta = detector.delta * ShapeContext(mesh).bbox_diagonal
    subset = np.sort(np.random.default_rng(args.seed).choice(n, size=min(args.subset, n), replace=False))
    reference, loop_wall, loop_cpu = timed(lambda: np.array([
        loop_response(mesh.vertices, indptr, indices, int(v), delta, detector.max_rings, detector.harris_k)
        for v in subset
    ]))

    finite = np.isfinite(reference)
    scale = np.abs(reference[finite]).max()
    error = np.abs(response[subset][finite] - reference[finite]).max() / scale
    for label, column, loop in (("wall", 0, loop_wall), ("CPU", 1, loop_cpu)):
        times = [t[column] for t in batched]
        median = statistics.median(times)
        per_batched, per_loop = median / n, loop / subset.size
        print(f"[{label}] H1 batched, whole mesh: median {median:.2f} s (best {min(times):.2f}) of {args.repeat}, "
              f"{1e6 * per_batched:.1f} us/vertex; loop on {subset.size} vertices: {loop:.2f} s, "
              f"{1e6 * per_loop:.1f} us/vertex (extrapolated {per_loop * n:.1f} s); "
              f"speed-up per vertex {per_loop / per_batched:.1f}x")
    print(f"H1 points: {points.size}")
    print(f"largest response difference on the subset / largest |response|: {error:.2e}")


if __name__ == "__main__":
    main()
