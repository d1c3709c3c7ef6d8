"""NearestFeature's exact geodesic Voronoi labels: the batched full-mesh scheme (before) against the
candidate-region scheme (after), on the TOSCA null shapes.

Run by hand from the repository root (not a test)::

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_nearest_feature.py ../shared/data/tosca \\
        --points-cache /tmp/nf-labels-points

For each null shape and detector setting it runs the setting on the null (not timed; with
``--points-cache DIR`` the points are kept in ``DIR`` and read back on the next run), computes the
exact multi-source distance to the points once (timed apart: both schemes start from it), then
times :func:`~shrecbench.plugins.metrics.voronoi_kernels.nearest_source_labels_batched` (before:
Dijkstra radii, spatially separated groups, one truncated exact run per group on the whole mesh)
and :func:`~shrecbench.plugins.metrics.voronoi_kernels.nearest_source_labels` (after: straight-line
candidates, one truncated run per source of an ambiguous vertex on that source's candidate
region). CPU seconds (``process_time``), as ratios measured in the same run; the labels of the
two are compared vertex by vertex (``differ`` must be 0). ``runs`` and ``run vertices`` count the
exact solver's calls of the after scheme and the vertices of the meshes they were given.
``--profile N`` prints the ``N`` costliest functions of each scheme (cProfile, CPU clock).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time
from pathlib import Path

import numpy as np

from shrecbench.core import Adjacency, Mesh, ShapeContext
from shrecbench.core.bench.paper import published as paper
from shrecbench.core.bench.run.jobs import RunConfig
from shrecbench.core.bench.run.plan import resolve
from shrecbench.core.bench.run.specs import MethodSpec
from shrecbench.core.bench.run.work import _Outputs
from shrecbench.core.bench.workers.registry import build_registry
from shrecbench.core.geometry.geodesic import exact_geodesic_distance
from shrecbench.core.geometry.io import read_mesh
from shrecbench.plugins.metrics import voronoi_kernels as vk


def feature_points(mesh: Mesh, ctx: ShapeContext, settings: list[str], cache: Path | None) -> dict[str, np.ndarray]:
    """The sorted unique points of each detector setting on ``mesh`` (read from / kept in ``cache``)."""
    registry = build_registry(())
    chosen = paper.select(settings)
    specs = [MethodSpec.parse(s.kind, s.spec) for s in chosen]
    outputs = _Outputs(mesh, ctx, registry, RunConfig("", "", tuple(specs), (), resolved=resolve(registry, specs, [])))
    points = {}
    for setting, spec in zip(chosen, specs):
        path = None if cache is None else cache / f"{mesh.name}-{setting.name}.npy"
        if path is not None and path.exists():
            points[setting.name] = np.load(path)
            continue
        points[setting.name] = np.unique(outputs.get(spec).points)
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            np.save(path, points[setting.name])
    return points


class CountingSolver:
    """The exact solver, counting its calls and the vertices of the meshes it is given."""

    def __init__(self) -> None:
        self.calls = self.vertices = 0

    def __call__(self, vertices: np.ndarray, faces: np.ndarray, sources: np.ndarray, radius: float) -> np.ndarray:
        self.calls += 1
        self.vertices += vertices.shape[0]
        return exact_geodesic_distance(vertices, faces, sources, radius)


PROFILE = 0  # functions to print per profiled call (--profile)


def cpu_seconds(function, *args, **kwargs):  # noqa: ANN001, ANN201 - a timing wrapper
    """``function(*args, **kwargs)`` and the CPU seconds it took (profiled when ``PROFILE``)."""
    profile = cProfile.Profile(time.process_time) if PROFILE else None
    start = time.process_time()
    if profile is not None:
        profile.enable()
    value = function(*args, **kwargs)
    seconds = time.process_time() - start
    if profile is not None:
        profile.disable()
        print(f"-- {function.__name__}: {seconds:.2f} CPU s")
        pstats.Stats(profile).sort_stats("tottime").print_stats(PROFILE)
    return value, seconds


def compare(mesh: Mesh, ctx: ShapeContext, sources: np.ndarray) -> dict[str, float]:
    """Time the distance, the before and the after labels on one null shape; count differing labels."""
    distance, t_distance = cpu_seconds(ctx.geodesic_distance, sources, memo=False)
    graph = ctx.get(Adjacency(weighted=True))
    full_mesh = lambda src, radius: exact_geodesic_distance(mesh.vertices, mesh.faces, src, radius)  # noqa: E731
    before, t_before = cpu_seconds(vk.nearest_source_labels_batched, mesh.vertices, sources, distance, graph,
                                   full_mesh, length_scale=ctx.length_unit)
    solver = CountingSolver()
    after, t_after = cpu_seconds(vk.nearest_source_labels, mesh.vertices, mesh.faces, sources, distance, solver,
                                 length_scale=ctx.length_unit)
    return {"distance": t_distance, "before": t_before, "after": t_after, "differ": int((before != after).sum()),
            "runs": solver.calls, "run_vertices": solver.vertices}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data", type=Path, help="folder of the TOSCA .off files")
    parser.add_argument("--nulls", nargs="*", default=["cat0", "michael1", "victoria0"])
    parser.add_argument("--settings", nargs="*", default=["HK1", "HK2", "SP2"])
    parser.add_argument("--points-cache", type=Path, default=None, help="keep the detectors' points here")
    parser.add_argument("--profile", type=int, default=0, help="print this many costliest functions of each scheme")
    args = parser.parse_args()
    global PROFILE
    PROFILE = args.profile
    print(f"{'null':<10} {'setting':<7} {'points':>6} {'distance s':>10} {'before s':>9} {'after s':>8} "
          f"{'ratio':>7} {'key ratio':>9} {'runs':>5} {'run vertices':>12} differ")
    total = {"distance": 0.0, "before": 0.0, "after": 0.0, "differ": 0}
    for null in args.nulls:
        mesh = read_mesh(args.data / f"{null}.off", name=null, report=False)
        ctx = ShapeContext(mesh)
        for setting, sources in feature_points(mesh, ctx, args.settings, args.points_cache).items():
            r = compare(mesh, ctx, sources)
            for k in total:
                total[k] += r[k]
            key_ratio = (r["distance"] + r["before"]) / max(r["distance"] + r["after"], 1e-9)
            print(f"{null:<10} {setting:<7} {sources.size:>6} {r['distance']:>10.2f} {r['before']:>9.2f} "
                  f"{r['after']:>8.2f} {r['before'] / max(r['after'], 1e-9):>6.1f}x {key_ratio:>8.1f}x "
                  f"{r['runs']:>5} {r['run_vertices']:>12,} {r['differ']}", flush=True)
    print(f"all: distance {total['distance']:.2f} s, before {total['before']:.2f} s, after {total['after']:.2f} s, "
          f"ratio {total['before'] / max(total['after'], 1e-9):.1f}x (with the distance "
          f"{(total['distance'] + total['before']) / max(total['distance'] + total['after'], 1e-9):.1f}x), "
          f"differing labels {total['differ']}")


if __name__ == "__main__":
    main()
