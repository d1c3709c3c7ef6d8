"""Time SP1 and SI per shape on michael1 and count SP1-SP3's points on the TOSCA null shapes.

Run by hand from the repository root (not a test)::

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_salient_spin.py

Times are printed in seconds and as ratios against baselines measured in the same run, so that
they can be compared across machines and loads:

* SP1 against one k-d tree ball-count query over every vertex at the largest filter radius
  (2.5 * k * sigma_6), the neighbour search any implementation of the filters has to make;
* SI against a ball-count query around SP1's points at the spin-image support radius.

Every context is fresh (no disk cache), so SP1's time is the cold time: scale maps, inhibition
and suppression. SP2 and SP3 on the same context reuse the saliency map (shown as "warm").
The ball sums run compiled when numba is installed (its compile or cache load is timed
separately, before the runs), or by the scipy path with ``--backend scipy``.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from scipy.spatial import cKDTree

from shrecbench.core import ShapeContext, default_registry, read_mesh
from shrecbench.plugins.salient import kernels
from shrecbench.core import VertexTree
from shrecbench.testing import tosca_dir


def timed(function):  # type: ignore[no-untyped-def]
    start = time.perf_counter()
    value = function()
    return value, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timing-shape", default="michael1")
    parser.add_argument("--count-shapes", nargs="*", default=["michael1", "victoria0", "cat0"])
    parser.add_argument("--projection", default=None, choices=("signed", "absolute"),
                        help="override the scale-map projection of SP1-SP3")
    parser.add_argument("--backend", default="auto", choices=("auto", "scipy"),
                        help="scipy: the chunked k-d tree path even when numba is installed")
    parser.add_argument("--sweep", nargs="*", type=float, default=[0.05, 0.1, 0.15, 0.2, 0.3],
                        help="also count the points at these thresholds (the saliency map is reused)")
    args = parser.parse_args()
    if args.backend == "scipy":
        sys.modules["numba"] = None  # as without numba: the plugin falls back
    # numba compiles (or loads from its disk cache) the ball kernels on first use: outside the timings
    start = time.perf_counter()
    if kernels._compiled("auto") is not None:
        tiny = np.eye(3)
        kernels.inhibit(kernels.gaussian_filter_positions(tiny, [0.5])[:, :, 0], cKDTree(tiny), [1.0])
        print(f"ball kernels: numba, compile or cache load {time.perf_counter() - start:.2f} s wall "
              "(excluded from the timings)")
    else:
        print("ball kernels: scipy (chunked k-d tree queries and sparse products)")
    root = tosca_dir()
    if root is None:
        raise SystemExit("the TOSCA subset (../shared/data/tosca) is not available")
    registry = default_registry()
    override = {} if args.projection is None else {"projection": args.projection}
    sp1 = registry.create("detector", "SP1", override)
    si = registry.create("descriptor", "SI")

    mesh = read_mesh(root / f"{args.timing_shape}.off")
    print(f"{args.timing_shape}: {mesh.n_vertices} vertices")
    # Baseline 1: the largest ball-count query of the filters.
    ctx = ShapeContext(mesh)
    maps_key = sp1.key.maps
    radius = maps_key.support * maps_key.dog_k * maps_key.n_scales * maps_key.epsilon * ctx.bbox_diagonal
    tree, tree_time = timed(lambda: cKDTree(mesh.vertices))
    sizes, query_time = timed(lambda: tree.query_ball_point(mesh.vertices, radius, return_length=True))
    print(f"  baseline: k-d tree build {tree_time:.2f} s; ball count at r = {radius:.3f} "
          f"(mean {np.mean(sizes):.0f} vertices per ball): {query_time:.2f} s")

    ctx = ShapeContext(mesh)
    _, normals_time = timed(lambda: (ctx.vertex_normals, ctx.adjacency, ctx.get(VertexTree())))
    _, maps_time = timed(lambda: ctx.get(maps_key))
    _, inhibit_time = timed(lambda: ctx.get(sp1.key))
    points, nms_time = timed(lambda: sp1.detect(mesh, ctx))
    sp1_time = normals_time + maps_time + inhibit_time + nms_time
    print(f"  SP1 cold: {sp1_time:.2f} s = {sp1_time / query_time:.1f} x baseline "
          f"(normals+adjacency+tree {normals_time:.2f}, scale maps {maps_time:.2f}, "
          f"normalize+inhibit {inhibit_time:.2f}, suppression {nms_time:.3f}); {points.size} points")
    for name in ("SP2", "SP3"):
        other, warm = timed(lambda name=name: registry.create("detector", name, override).detect(mesh, ctx))
        print(f"  {name} warm (saliency map reused): {warm:.3f} s; {other.size} points")

    bin_length = si.bin_length(ctx)
    width = si.image_width
    si_radius = float(np.hypot((width - 1) * bin_length, (width - 1) * bin_length / 2))
    tree = ctx.get(VertexTree())
    si_sizes, si_query = timed(lambda: tree.query_ball_point(mesh.vertices[points], si_radius, return_length=True))
    images, si_time = timed(lambda: si.describe(mesh, ctx, points))
    print(f"  SI on SP1's {points.size} points: {si_time:.3f} s = {si_time / si_query:.1f} x its baseline "
          f"(ball count at r = {si_radius:.3f}, mean {np.mean(si_sizes):.0f} vertices: {si_query:.4f} s); "
          f"descriptor {images.shape}")

    if not args.count_shapes:
        return
    print("\npoints per null shape" + (f" (projection={args.projection})" if args.projection else ""))
    table = {}
    for name in args.count_shapes:
        shape = mesh if name == args.timing_shape else read_mesh(root / f"{name}.off")
        shape_ctx = ctx if name == args.timing_shape else ShapeContext(shape)
        table[name] = [registry.create("detector", s, override).detect(shape, shape_ctx).size
                       for s in ("SP1", "SP2", "SP3")]
        sweep = [registry.create("detector", "salient", {**override, "threshold": t}).detect(shape, shape_ctx).size
                 for t in args.sweep]
        print(f"  {name:10s} SP1 {table[name][0]:4d}  SP2 {table[name][1]:4d}  SP3 {table[name][2]:4d}   "
              + "threshold sweep " + ", ".join(f"{t:g}: {c}" for t, c in zip(args.sweep, sweep)))
    mean = np.mean(list(table.values()), axis=0)
    print(f"  {'mean':10s} SP1 {mean[0]:6.1f}  SP2 {mean[1]:6.1f}  SP3 {mean[2]:6.1f}   (paper: 88, 205, 409)")


if __name__ == "__main__":
    main()
