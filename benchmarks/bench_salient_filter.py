"""SP1's Gaussian filters: the compiled ball sums with float64 exponentials (before) and float32 (after).

Run by hand from the repository root (not a test; needs numba and the TOSCA meshes)::

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_salient_filter.py \\
        --shapes cat0,michael1,victoria0

Timing, on ``--time-shape`` (michael1 by default): the 11 filters of SP1-SP3 (sigma = 1..6 eps
and 2.5 sigma, eps = 0.1% of the bounding-box diagonal, support 2.5 sigma) with the kernel as it
was (:func:`float64_sums`, a copy kept here as the reference) and as it is
(:func:`shrecbench.plugins.salient.compiled.gaussian_sums`) on the same grid, alternately; the
smallest CPU seconds (``process_time``) of ``--repeat`` runs of each and their ratio, the largest
move of a filtered position (in eps), and the neighbour search alone (what no exponential can
save).

Points, on each of ``--shapes``: the saliency map computed with either kernel (fresh shape
contexts), and the SP1, SP2 and SP3 points (the same map, thresholds 0.3, 0.2, 0.1): their counts,
how many are the same vertex, and how many of the others have a point of the other set within
one edge; also the largest relative change of the scale maps, and how many vertices' saliency
moved (the inhibition keeps a value above 0.85 of its ball's and zeroes it otherwise, and Itti's
normalization scales a whole map by its local maxima: a value at the edge of either test may flip
with round-off and move a whole map).
"""

from __future__ import annotations

import argparse
import contextlib
import time
from collections.abc import Iterator

import numba
import numpy as np
import scipy.sparse as sp

from shrecbench.core import ShapeContext, read_mesh
from shrecbench.plugins.salient import compiled, kernels
from shrecbench.plugins.salient.detector import PARAMS, PRESETS, SalientPointDetector
from shrecbench.testing import tosca_dir


@numba.njit(nogil=True)
def float64_sums(points, cells, dims, start, reach, radii, scales):  # type: ignore[no-untyped-def]
    """The kernel before: the same sums with float64 exponentials."""
    n, size = points.shape[0], radii.size
    squared = radii * radii
    out = np.zeros((n, size, 4))
    found, found_d2, found_inner = compiled._buffers(n)
    for p in range(n):
        x, y, z = points[p, 0], points[p, 1], points[p, 2]
        for r in range(size):
            out[p, r, 0] += x
            out[p, r, 1] += y
            out[p, r, 2] += z
            out[p, r, 3] += 1.0
        count = compiled._later_neighbours(p, points, cells, dims, start, reach, squared, found, found_d2, found_inner)
        for t in range(count):
            q, d2 = found[t], found_d2[t]
            qx, qy, qz = points[q, 0], points[q, 1], points[q, 2]
            for r in range(found_inner[t], size):
                w = np.exp(d2 * scales[r])
                out[p, r, 0] += w * qx
                out[p, r, 1] += w * qy
                out[p, r, 2] += w * qz
                out[p, r, 3] += w
                out[q, r, 0] += w * x
                out[q, r, 1] += w * y
                out[q, r, 2] += w * z
                out[q, r, 3] += w
    return out


@numba.njit(nogil=True)
def search_only(points, cells, dims, start, reach, radii, scales):  # type: ignore[no-untyped-def]
    """The neighbour search of the kernels alone: ``(pairs, sum of their squared distances)``."""
    n = points.shape[0]
    squared = radii * radii
    found, found_d2, found_inner = compiled._buffers(n)
    pairs, total = 0, 0.0
    for p in range(n):
        count = compiled._later_neighbours(p, points, cells, dims, start, reach, squared, found, found_d2, found_inner)
        pairs += count
        for t in range(count):
            total += found_d2[t]
    return pairs, total


@contextlib.contextmanager
def reference_kernel() -> Iterator[None]:
    """:mod:`.kernels` calls :func:`float64_sums` instead of the compiled kernel meanwhile."""
    kept = compiled.gaussian_sums
    compiled.gaussian_sums = float64_sums
    try:
        yield
    finally:
        compiled.gaussian_sums = kept


def timing(shape: str, repeat: int) -> None:
    mesh = read_mesh(tosca_dir() / f"{shape}.off")
    epsilon = 0.001 * ShapeContext(mesh).bbox_diagonal
    sigmas = epsilon * np.arange(1, 7)
    both = np.unique(np.round(np.concatenate([sigmas, 2.5 * sigmas]) / epsilon, 9)) * epsilon
    radii, scales = 2.5 * both, -0.5 / both**2
    vertices = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    tiny = kernels._grid(compiled, vertices[:200].copy(), float(radii[-1]))[1:]
    for kernel in (float64_sums, compiled.gaussian_sums, search_only):
        kernel(*tiny, radii, scales)  # compile first
    grid = kernels._grid(compiled, vertices, float(radii[-1]))[1:]
    best = {"before": np.inf, "after": np.inf, "search": np.inf}
    sums = {}
    for _ in range(repeat):
        for name, kernel in (("before", float64_sums), ("after", compiled.gaussian_sums), ("search", search_only)):
            start = time.process_time()
            sums[name] = kernel(*grid, radii, scales)
            best[name] = min(best[name], time.process_time() - start)
    pairs = sums["search"][0]
    before = sums["before"][:, :, :3] / sums["before"][:, :, 3:]
    after = sums["after"][:, :, :3] / sums["after"][:, :, 3:]
    print(f"{shape}: {mesh.n_vertices} vertices, {both.size} filters, largest radius {radii[-1]:.3f}, {pairs:,} pairs")
    print(
        f"  before (float64 exp) {best['before']:.3f} CPU s, after (float32 exp) {best['after']:.3f} CPU s, "
        f"ratio {best['before'] / best['after']:.2f}x; neighbour search alone {best['search']:.3f} CPU s"
    )
    print(f"  largest move of a filtered position: {np.abs(after - before).max() / epsilon:.2e} eps")


def _within_one_edge(points: np.ndarray, others: np.ndarray, ring: sp.csr_matrix) -> int:
    """How many of ``points`` not in ``others`` have one of ``others`` among their 1-ring."""
    alone = np.setdiff1d(points, others)
    if alone.size == 0:
        return 0
    mask = np.zeros(ring.shape[0])
    mask[others] = 1.0
    return int(np.count_nonzero(ring[alone] @ mask))


def points(shape: str) -> None:
    mesh = read_mesh(tosca_dir() / f"{shape}.off")
    params = {p.name: p.default for p in PARAMS}
    saliency, maps = {}, {}
    for name in ("before", "after"):
        ctx = ShapeContext(mesh)
        detector = SalientPointDetector(**params)
        with reference_kernel() if name == "before" else contextlib.nullcontext():
            saliency[name] = detector.saliency(ctx)
            maps[name] = ctx.get(detector.key.maps)
    ring = sp.csr_matrix(ctx.adjacency)
    map_change = np.abs(maps["after"] - maps["before"]).max() / np.abs(maps["before"]).max()
    top = np.abs(saliency["before"]).max()
    moved = np.abs(saliency["after"] - saliency["before"]) > 1e-6 * top
    print(
        f"{shape}: {mesh.n_vertices} vertices; scale maps: largest change {map_change:.1e} of their maximum; "
        f"saliency: {int(moved.sum())} vertices changed by more than 1e-6 of its maximum (a threshold test "
        f"decided the other way), by at most {np.abs(saliency['after'] - saliency['before']).max() / top:.1e}"
    )
    for setting, preset in PRESETS.items():
        found = {
            name: kernels.non_maximum_suppression(saliency[name], ring, preset["threshold"], "component")
            for name in saliency
        }
        b, a = np.asarray(found["before"]), np.asarray(found["after"])
        same = np.intersect1d(b, a).size
        near = _within_one_edge(a, b, ring) + _within_one_edge(b, a, ring)
        print(
            f"  {setting}: {b.size} -> {a.size} points, {same} the same vertex, "
            f"{b.size + a.size - 2 * same - near} of the others not within one edge of the other set"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-shape", default="michael1")
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--shapes", default="cat0,michael1,victoria0", help="comma-separated TOSCA names ('' = none)")
    args = parser.parse_args()
    if tosca_dir() is None:
        raise SystemExit("the TOSCA data are not here (set SHRECBENCH_TOSCA)")
    if args.time_shape:
        timing(args.time_shape, args.repeat)
    for shape in filter(None, args.shapes.split(",")):
        points(shape)


if __name__ == "__main__":
    main()
