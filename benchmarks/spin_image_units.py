"""SI against scaled and resampled copies of a TOSCA null shape, for each bin choice (docs/methods/spin_image.md).

    OMP_NUM_THREADS=1 PYTHONPATH=. python benchmarks/spin_image_units.py michael1 [--tosca DIR]

Each copy is described on its own SP1 points and scored by the descriptor distance against the
null shape (the copy has the null shape's length unit, as the runner gives it). Prints one line
per copy: the distance for each variant.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from shrecbench.core import Correspondence, MethodOutput, ShapeContext, ShapePair, default_registry, read_mesh
from shrecbench.testing import tosca_dir

VARIANTS = {
    "median (before)": {"resolution": "median"},
    "scene (default)": {},
    "scene, scene_unit=shape": {"scene_unit": "shape"},
    "scene, normalize=sum": {"normalize": "sum"},
    "scene, weighting=area": {"weighting": "area"},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("null", nargs="?", default="michael1")
    parser.add_argument("--tosca", default=None, help="TOSCA directory (default: ../shared/data/tosca)")
    args = parser.parse_args()
    root = args.tosca or tosca_dir()
    registry = default_registry()
    null = read_mesh(f"{root}/{args.null}.off", name=args.null)
    null_ctx = ShapeContext(null)
    sp1, metric = registry.create("detector", "SP1"), registry.create("metric", "descriptor-distance")
    null_points = sp1.detect(null, null_ctx)
    copies = [(f"scale x{f:g}", null.with_vertices(null.vertices * f), Correspondence.identity(null.n_vertices), f)
              for f in (0.5, 2.0)]
    sampling = registry.create("transformation", "sampling")
    for strength in (1, 3, 5):
        shape = sampling.apply(null, strength, np.random.default_rng(strength), null_ctx)
        copies.append((f"sampling.{strength} ({shape.mesh.n_vertices} vertices)", shape.mesh, shape.correspondence, 1.0))
    for label, mesh, corr, factor in copies:
        ctx = ShapeContext(mesh, length_unit=null_ctx.length_unit)
        points = sp1.detect(mesh, ctx)
        pair = ShapePair(null_ctx, ctx, corr, "", 1, factor)
        cells = []
        for name, params in VARIANTS.items():
            si = registry.create("descriptor", "SI", params)
            start = time.perf_counter()
            f = si.describe(mesh, ctx, points)
            seconds = time.perf_counter() - start
            g = si.describe(null, null_ctx, null_points)
            q = metric.compute(pair, MethodOutput(points=null_points, descriptors=g), MethodOutput(points=points, descriptors=f))
            cells.append(f"{name}: {q['descriptor-distance']:.3f} (bin {si.bin_length(ctx):.3f}, {seconds:.2f} s)")
        print(f"{args.null} {label}: |F(X)| = {null_points.size}, |F(Y)| = {points.size}; " + "; ".join(cells), flush=True)


if __name__ == "__main__":
    main()
