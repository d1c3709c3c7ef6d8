"""SP1's Gaussian filters: the compiled ball sums with the library's exponential (before) and with
the vectorized table-and-polynomial exponential over radius-sorted neighbour lists (after).

Run by hand from the repository root (not a test; needs numba and the TOSCA meshes)::

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_salient_filter.py

Timing, on each of ``--time-shapes``: the 11 filters of SP1-SP3 (sigma = 1..6 eps and 2.5 sigma,
eps = 0.1% of the bounding-box diagonal, support 2.5 sigma) with the kernel as it was
(:func:`library_exp_sums`, a copy kept here as the reference: one ``exp`` call per pair and
filter) and as it is (:func:`shrecbench.plugins.salient.compiled.gaussian_sums`) on the same grid,
alternately; the smallest CPU seconds (``process_time``) of ``--repeat`` runs of each, their
ratio, the neighbour search alone (what no exponential can save), and the largest move of a
filtered position relative to the largest move any filter makes (``|g(x) - x|``, the quantity the
difference of Gaussians is built from).

Points, on each of ``--shapes`` (TOSCA null names, or ``NAME.CLASS.STRENGTH`` for a transformed
shape generated here with the registry's transformation and seed 0): the saliency map computed
with either kernel (fresh shape contexts), and the SP1, SP2 and SP3 points (the same map,
thresholds 0.3, 0.2, 0.1): their counts, how many are the same vertex, and how many of the
others have no point of the other set within one edge; also the largest change of the scale maps
relative to their largest magnitude. ``--baseline previous`` (the default) compares with the
kernels before issue 20's fourth round (:mod:`salient_previous`: branchy neighbour search,
point-major sums, radius-major inhibition counts), ``library-exp`` with :func:`library_exp_sums`.

Against the previous kernels, on each of ``--unit-shapes``: CPU seconds of the Gaussian sums, of
the inhibition counts (on the shape's own normalized maps) and of one whole SP1 unit (a fresh
shape context: normals, adjacency, filters, normalization, inhibition, suppression), previous and
current alternately ``--repeat`` times; the medians, their ratio, and whether the sums and counts
are bit for bit the same.
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import os
import pstats
import time
from collections.abc import Iterator

import numba
import numpy as np
import scipy.sparse as sp
from salient_previous import previous_gaussian_sums, previous_inhibition_counts

from shrecbench.core import Mesh, ShapeContext, default_registry, read_mesh
from shrecbench.plugins.salient import compiled, kernels
from shrecbench.plugins.salient.detector import PRESETS, SalientPointDetector
from shrecbench.plugins.salient.keys import _sigmas
from shrecbench.testing import tosca_dir

SHAPES = ("cat0,cat1,michael1,michael2,michael11,michael12,victoria0,victoria1,victoria2,victoria4,"
          "cat0.noise.5,cat0.sampling.5,cat0.holes.5,cat0.scale.5,michael1.noise.3,michael1.shotnoise.5,"
          "michael1.microholes.5,victoria0.localscale.5,victoria0.topology.5,victoria0.holes.3,michael1.holes.3,"
          "victoria0.noise.3")


@numba.njit(nogil=True, inline="always")
def reference_neighbours(p, points, cells, dims, start, reach, squared, found, found_d2, found_inner):  # type: ignore[no-untyped-def]
    """The neighbour search before (the innermost radius found by stepping up from the first)."""
    radius2 = squared[squared.size - 1]
    ci, cj, ck = cells[p, 0], cells[p, 1], cells[p, 2]
    own = (ci * dims[1] + cj) * dims[2] + ck
    x, y, z = points[p, 0], points[p, 1], points[p, 2]
    count = 0
    for a in range(max(ci - reach, 0), min(ci + reach + 1, dims[0])):
        for b in range(max(cj - reach, 0), min(cj + reach + 1, dims[1])):
            column = (a * dims[1] + b) * dims[2]
            first, last = column + max(ck - reach, 0), column + min(ck + reach + 1, dims[2])
            if last <= own:
                continue
            lo = p + 1 if first <= own else start[first]
            for q in range(lo, start[last]):
                dx, dy, dz = points[q, 0] - x, points[q, 1] - y, points[q, 2] - z
                d2 = dx * dx + dy * dy + dz * dz
                if d2 <= radius2:
                    inner = 0
                    while squared[inner] < d2:
                        inner += 1
                    found[count], found_d2[count], found_inner[count] = q, d2, inner
                    count += 1
    return count


@numba.njit(nogil=True)
def library_exp_sums(points, cells, dims, start, reach, radii, scales, squarings):  # type: ignore[no-untyped-def]
    """The kernel before: the same sums, one library ``exp`` per pair and filter, each added as it
    comes, over :func:`reference_neighbours`."""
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
        count = reference_neighbours(p, points, cells, dims, start, reach, squared, found, found_d2, found_inner)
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
def search_only(points, cells, dims, start, reach, radii, scales, squarings):  # type: ignore[no-untyped-def]
    """The neighbour search of the kernel (after) alone: ``(pairs, pair-filter terms, a checksum)``."""
    n = points.shape[0]
    squared = radii * radii
    lut = compiled.radius_lut(squared)
    found, found_d2, found_inner = compiled._buffers(n)
    pairs, terms, total = 0, 0, 0.0
    for p in range(n):
        count = compiled._later_neighbours(p, points, cells, dims, start, reach, squared, lut, found, found_d2,
                                           found_inner)
        pairs += count
        for t in range(count):
            total += found_d2[t]
            terms += radii.size - found_inner[t]
    return pairs, terms, total


def library_exp_layout(*args):  # type: ignore[no-untyped-def]
    """:func:`library_exp_sums` in the current kernel's layout ``(S, n, 4)``."""
    return np.ascontiguousarray(library_exp_sums(*args).transpose(1, 0, 2))


BASELINES = {
    "previous": {"gaussian_sums": previous_gaussian_sums, "inhibition_counts": previous_inhibition_counts},
    "library-exp": {"gaussian_sums": library_exp_layout},
}
"""The kernels each ``--baseline`` puts in place of :mod:`.compiled`'s."""


@contextlib.contextmanager
def reference_kernel(baseline: str = "previous") -> Iterator[None]:
    """:mod:`.kernels` calls the ``baseline`` kernels instead of the compiled ones meanwhile."""
    kept = {name: getattr(compiled, name) for name in BASELINES[baseline]}
    for name, kernel in BASELINES[baseline].items():
        setattr(compiled, name, kernel)
    try:
        yield
    finally:
        for name, kernel in kept.items():
            setattr(compiled, name, kernel)


def load(shape: str) -> Mesh:
    """A TOSCA null shape, or ``NAME.CLASS.STRENGTH`` generated from it (seed 0)."""
    name, *rest = shape.split(".")
    mesh = read_mesh(tosca_dir() / f"{name}.off", report=False)
    if not rest:
        return mesh
    klass, strength = rest[0], int(rest[1])
    transformation = default_registry().create("transformation", klass)
    return transformation.apply(mesh, strength, np.random.default_rng(0), ShapeContext(mesh), ()).mesh


def timing(shape: str, repeat: int) -> None:
    mesh = load(shape)
    epsilon = 0.001 * ShapeContext(mesh).bbox_diagonal
    sigmas = epsilon * np.arange(1, 7)
    both = np.unique(np.round(np.concatenate([sigmas, 2.5 * sigmas]) / epsilon, 9)) * epsilon
    radii, scales = 2.5 * both, -0.5 / both**2
    squarings = compiled.halvings(float(np.max(-scales * radii**2)))
    vertices = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    tiny = kernels._grid(compiled, vertices[:200].copy(), float(radii[-1]))[1:]
    for kernel in (library_exp_sums, compiled.gaussian_sums, search_only):
        kernel(*tiny, radii, scales, squarings)  # compile first
    grid = kernels._grid(compiled, vertices, float(radii[-1]))[1:]
    best = {"before": np.inf, "after": np.inf, "search": np.inf}
    sums = {}
    for _ in range(repeat):
        for name, kernel in (("before", library_exp_sums), ("after", compiled.gaussian_sums), ("search", search_only)):
            start = time.process_time()
            sums[name] = kernel(*grid, radii, scales, squarings)
            best[name] = min(best[name], time.process_time() - start)
    pairs, terms, _ = sums["search"]
    before = sums["before"][:, :, :3] / sums["before"][:, :, 3:]
    after = (sums["after"][:, :, :3] / sums["after"][:, :, 3:]).transpose(1, 0, 2)
    points = grid[0][:, None, :]
    print(f"{shape}: {mesh.n_vertices} vertices, {both.size} filters, largest radius {radii[-1]:.3f}, "
          f"{pairs:,} pairs, {terms:,} pair-filter terms")
    print(f"  before (library exp) {best['before']:.3f} CPU s, after (vectorized exp) {best['after']:.3f} CPU s, "
          f"ratio {best['before'] / best['after']:.2f}x; neighbour search alone {best['search']:.3f} CPU s")
    print(f"  largest move of a filtered position: {np.abs(after - before).max() / np.abs(before - points).max():.1e} "
          f"of the largest filter displacement, {np.abs(after - before).max() / epsilon:.1e} eps")


def _within_one_edge(points: np.ndarray, others: np.ndarray, ring: sp.csr_matrix) -> int:
    """How many of ``points`` not in ``others`` have one of ``others`` among their 1-ring."""
    alone = np.setdiff1d(points, others)
    if alone.size == 0:
        return 0
    mask = np.zeros(ring.shape[0])
    mask[others] = 1.0
    return int(np.count_nonzero(ring[alone] @ mask))


def points(shape: str, baseline: str = "previous") -> bool:
    """Print the comparison; ``True`` when every setting has the same points (count, vertex or one edge)."""
    mesh = load(shape)
    saliency, maps = {}, {}
    for name in ("before", "after"):
        ctx = ShapeContext(mesh)
        detector = SalientPointDetector()
        with reference_kernel(baseline) if name == "before" else contextlib.nullcontext():
            saliency[name] = detector.saliency(ctx)
            maps[name] = ctx.get(detector.key.maps)
    ring = sp.csr_matrix(ctx.adjacency)
    map_change = np.abs(maps["after"] - maps["before"]).max() / np.abs(maps["before"]).max()
    top = np.abs(saliency["before"]).max()
    identical = "bit for bit the same" if np.array_equal(maps["after"], maps["before"]) else "not bit for bit"
    same_saliency = "bit for bit the same" if np.array_equal(saliency["after"], saliency["before"]) else "not bit for bit"
    print(f"{shape}: {mesh.n_vertices} vertices; scale maps: {identical}, largest change {map_change:.1e} of their "
          f"maximum; saliency: {same_saliency}, largest change "
          f"{np.abs(saliency['after'] - saliency['before']).max() / top:.1e} of its maximum")
    agree = True
    for setting, preset in PRESETS.items():
        found = {
            name: kernels.non_maximum_suppression(saliency[name], ring, preset["threshold"], "component")
            for name in saliency
        }
        b, a = np.asarray(found["before"]), np.asarray(found["after"])
        same = np.intersect1d(b, a).size
        far = b.size + a.size - 2 * same - _within_one_edge(a, b, ring) - _within_one_edge(b, a, ring)
        agree &= b.size == a.size and far == 0
        print(f"  {setting}: {b.size} -> {a.size} points, {same} the same vertex, "
              f"{far} of the others not within one edge of the other set")
    return agree


def _inhibition_inputs(ctx: ShapeContext, detector: SalientPointDetector) -> tuple:
    """The compiled inhibition counts' arguments on ``ctx``'s shape: its normalized scale maps in grid order."""
    key = detector.key
    maps = np.abs(ctx.get(key.maps))
    normalized = np.array([kernels.itti_normalize(m, ctx.adjacency) for m in maps])
    radii = key.inhibition_support * _sigmas(ctx, key.maps.epsilon, key.maps.n_scales)
    order, *grid = kernels._grid(compiled, np.ascontiguousarray(ctx.mesh.vertices, dtype=np.float64), float(radii[-1]))
    return (*grid, radii, np.ascontiguousarray(normalized[:, order]))


def _sp1_unit(mesh: Mesh) -> np.ndarray:
    """One SP1 unit: a fresh shape context, the registry's SP1 detector."""
    return default_registry().create("detector", "SP1").detect(mesh, ShapeContext(mesh))


def unit_timing(shape: str, repeat: int) -> None:
    """Previous against current kernels on ``shape``: medians of ``repeat`` alternating CPU seconds."""
    mesh = load(shape)
    ctx = ShapeContext(mesh)
    detector = SalientPointDetector()
    epsilon = detector.key.maps.epsilon * ctx.bbox_diagonal
    sigmas = epsilon * np.arange(1, 7)
    both = np.unique(np.round(np.concatenate([sigmas, 2.5 * sigmas]) / epsilon, 9)) * epsilon
    radii, scales = 2.5 * both, -0.5 / both**2
    squarings = compiled.halvings(float(np.max(-scales * radii**2)))
    grid = kernels._grid(compiled, np.ascontiguousarray(mesh.vertices, dtype=np.float64), float(radii[-1]))[1:]
    sums_args = (*grid, radii, scales, squarings)
    counts_args = _inhibition_inputs(ctx, detector)
    cases = {
        "Gaussian sums": (previous_gaussian_sums, compiled.gaussian_sums, sums_args),
        "inhibition counts": (previous_inhibition_counts, compiled.inhibition_counts, counts_args),
    }
    _sp1_unit(mesh)  # compiles or loads every kernel of the unit
    with reference_kernel("previous"):
        _sp1_unit(mesh)
    seconds: dict[tuple[str, str], list[float]] = {}
    same = {}
    for _ in range(repeat):
        for case, (old, new, args) in cases.items():
            results = []
            for version, kernel in (("previous", old), ("current", new)):
                start = time.process_time()
                results.append(kernel(*args))
                seconds.setdefault((case, version), []).append(time.process_time() - start)
            same[case] = all(np.array_equal(a, b) for a, b in zip(np.atleast_1d(results[0]), np.atleast_1d(results[1])))
        found = []
        for version in ("previous", "current"):
            with reference_kernel("previous") if version == "previous" else contextlib.nullcontext():
                start = time.process_time()
                found.append(_sp1_unit(mesh))
                seconds.setdefault(("SP1 unit", version), []).append(time.process_time() - start)
        same["SP1 unit"] = np.array_equal(found[0], found[1])
    print(f"{shape}: {mesh.n_vertices} vertices; CPU s, median of {repeat} alternating runs (previous -> current)")
    for case in (*cases, "SP1 unit"):
        old, new = (float(np.median(seconds[case, version])) for version in ("previous", "current"))
        what = "points" if case == "SP1 unit" else "results"
        print(f"  {case}: {old:.3f} -> {new:.3f} CPU s, ratio {old / new:.2f}x; "
              f"{what} {'bit for bit the same' if same[case] else 'DIFFERENT'}")


PROFILE_PARTS = (
    ("Gaussian sums (`compiled.gaussian_sums`)", "compiled.py", "gaussian_sums"),
    ("grid bucketing (`compiled.grid_order`, 2 calls)", "compiled.py", "grid_order"),
    ("filter wrapper (`gaussian_filter_positions`: sort, divide, permute)", "kernels.py", "gaussian_filter_positions"),
    ("DoG + projection (`dog_scale_maps`)", "kernels.py", "dog_scale_maps"),
    ("inhibition counts (`compiled.inhibition_counts`)", "compiled.py", "inhibition_counts"),
    ("inhibit wrapper (ring neighbours, permute)", "kernels.py", "inhibit"),
    ("Itti normalization (6 maps)", "kernels.py", "itti_normalize"),
    ("non-maximum suppression", "kernels.py", "non_maximum_suppression"),
    ("vertex normals", "context.py", "vertex_normals"),
)
"""Rows of :func:`profile`: label, file and function; the compiled kernels and the wrappers count
their own time (``tottime``: a wrapper's numpy calls are in "everything else"), the others with
what they call (``cumtime``)."""


def _profiled_unit(mesh: Mesh) -> tuple[float, dict]:
    """CPU seconds of one SP1 unit under cProfile (process-time clock) and its statistics."""
    profiler = cProfile.Profile(time.process_time)
    start = time.process_time()
    profiler.enable()
    _sp1_unit(mesh)
    profiler.disable()
    return time.process_time() - start, pstats.Stats(profiler).stats  # type: ignore[attr-defined]


def profile(shapes: list[str]) -> None:
    """Print, as a markdown table, where one SP1 unit's CPU seconds go on each shape, with the
    previous kernels and with the current ones (one profiled unit each, after a warm-up)."""
    columns: dict[str, dict[str, float]] = {}
    for shape in shapes:
        mesh = load(shape)
        for version in ("previous", "current"):
            with reference_kernel("previous") if version == "previous" else contextlib.nullcontext():
                _sp1_unit(mesh)  # compiles or loads the kernels
                total, stats = _profiled_unit(mesh)
            column = columns.setdefault(f"{shape} {version}", {})
            for label, filename, function in PROFILE_PARTS:
                own = label.startswith(("Gaussian sums", "grid", "filter", "DoG", "inhibit"))
                column[label] = sum(
                    value[2] if own else value[3] for key, value in stats.items()
                    if key[0].endswith(FILES.get(filename, (filename,))) and key[2] in (function, BASELINE_NAMES.get(function)))
            column["everything else"] = total - sum(column.values())
            column["**SP1 unit**"] = total
        print(f"profiled {shape}: {mesh.n_vertices} vertices, load average {os.getloadavg()[0]:.1f}", flush=True)
    print("| part | " + " | ".join(columns) + " |")
    print("|---|" + "---:|" * len(columns))
    for label in columns[next(iter(columns))]:
        print(f"| {label} | " + " | ".join(f"{column[label]:.3f}" for column in columns.values()) + " |")


BASELINE_NAMES = {"gaussian_sums": "previous_sums", "inhibition_counts": "previous_inhibition_counts"}
"""The previous kernels' names in :mod:`salient_previous` (profiled in its file, not compiled.py)."""
FILES = {"compiled.py": ("compiled.py", "salient_previous.py")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-shapes", default="", help="against library_exp_sums; comma-separated ('' = none)")
    parser.add_argument("--unit-shapes", default="cat0,michael1,michael1.noise.3,victoria0.holes.3",
                        help="comma-separated ('' = none)")
    parser.add_argument("--profile-shapes", default="", help="profile one SP1 unit on each; comma-separated")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--shapes", default=SHAPES, help="comma-separated ('' = none)")
    parser.add_argument("--baseline", choices=sorted(BASELINES), default="previous",
                        help="the kernels the points are compared with")
    args = parser.parse_args()
    if tosca_dir() is None:
        raise SystemExit("the TOSCA data are not here (set SHRECBENCH_TOSCA)")
    print(f"load average {os.getloadavg()}")
    for shape in filter(None, args.time_shapes.split(",")):
        timing(shape, args.repeat)
    if args.profile_shapes:
        profile(args.profile_shapes.split(","))
    for shape in filter(None, args.unit_shapes.split(",")):
        unit_timing(shape, args.repeat)
    shapes = list(filter(None, args.shapes.split(",")))
    agreeing = sum(points(shape, args.baseline) for shape in shapes)
    print(f"{agreeing} of {len(shapes)} shapes: SP1-SP3 the same points (count, vertex or within one edge)")
    print(f"load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
