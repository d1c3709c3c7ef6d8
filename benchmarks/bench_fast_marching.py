"""Benchmark and validation: MeshLP's local geodesics by fast marching against exact MMP (issue 20).

For each shape (the TOSCA nulls and poses by default; ``--data DIR`` adds the strength-5 shapes of
a generated data set), on the simplified area-1 copy that HK1/HK2/SHK1/SHK2 use, measured in the
same run, one BLAS thread:

* the CPU seconds of the local distances at MeshLP's cut-off ``r = 3 sqrt(4t)`` both ways and
  their ratio (exact / fast marching);
* (a) the distance error of fast marching against exact within the cut-off: median, mean signed
  and max relative error over the pairs both keep, and the share of pairs whose membership in
  the cut-off ball changes;
* (b) the first 20 nonzero MeshLP eigenvalues with each distance: the largest relative difference;
* (c) with ``--poses``: how much the first 20 change between michael1/michael2 and
  victoria0/victoria1, with each distance and with the cotangent operator;
* (d) HK1 and HK2 points with each distance: counts; on the simplified mesh, where they are
  detected, the share of the exact version's points found at the same vertex and within one edge;
  on the original mesh, the largest geodesic distance from an exact point to the nearest
  fast-marching point, in units of the repeatability radius R (5 TOSCA units).

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_fast_marching.py [--shapes cat0,michael1] [--data DIR] [--poses]

No disk cache is used; the tolerances the project states (docs/performance.md) are printed beside
the figures, with ``ok`` or ``OVER``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from shrecbench.core import ShapeContext, default_registry, read_mesh
from shrecbench.core.geometry import laplacian
from shrecbench.core.geometry.fast_marching import local_fast_marching_distances
from shrecbench.plugins.heat_kernel.keys import HeatKernelSetup

TOSCA = Path(os.environ.get("SHRECBENCH_TOSCA", Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "tosca"))
EIGENVALUE_TOLERANCE = 0.015
"""(b): the first 20 nonzero eigenvalues within 1.5% of the exact-geodesic operator's (issue 20)."""


def distance_errors(fast: sp.csr_matrix, exact: sp.csr_matrix) -> dict[str, float]:
    """(a) relative errors over the pairs both matrices hold, and the share of pairs held by one only."""
    both = (fast > 0).multiply(exact > 0).tocoo()
    a = np.asarray(fast[both.row, both.col]).ravel()
    e = np.asarray(exact[both.row, both.col]).ravel()
    relative = (a - e) / e
    changed = (fast > 0).sum() + (exact > 0).sum() - 2 * both.nnz
    return {
        "median_error": float(np.median(np.abs(relative))),
        "mean_signed_error": float(relative.mean()),
        "max_error": float(np.abs(relative).max()),
        "membership_change": float(changed / max((exact > 0).sum(), 1)),
    }


def points_agreement(exact: np.ndarray, fast: np.ndarray, adjacency: sp.csr_matrix) -> dict[str, float]:
    """(d) counts, and the share of the exact points with a fast-marching point at the same vertex / within one edge."""
    same = np.isin(exact, fast)
    near = np.asarray(adjacency[exact][:, fast].sum(axis=1)).ravel() > 0
    return {
        "count_exact": int(exact.size),
        "count_fast": int(fast.size),
        "same_vertex": float(same.mean()) if exact.size else 1.0,
        "within_one_edge": float((same | near).mean()) if exact.size else 1.0,
    }


def largest_displacement(ctx: ShapeContext, exact: np.ndarray, fast: np.ndarray) -> float:
    """(d) the largest geodesic distance from an exact point to the nearest fast-marching point, in units of R."""
    if exact.size == 0 or fast.size == 0:
        return 0.0 if exact.size == fast.size else float("inf")
    radius = 5.0 * ctx.length_unit
    return float(ctx.geodesic_distance(fast, max_distance=20 * radius)[exact].max() / radius)


def measure(path: Path) -> dict[str, object]:
    """Every figure of the module docstring for one mesh file."""
    mesh = read_mesh(path)
    ctx = ShapeContext(mesh)
    setup = HeatKernelSetup()
    simplified = setup.shape(ctx).mesh
    v, f = simplified.vertices, simplified.faces
    radius = setup.meshlp_cutoff * np.sqrt(4.0 * laplacian.meshlp_time(v, f, setup.meshlp_time_factor))
    start = time.process_time()
    exact = laplacian.local_geodesic_distances(v, f, radius)
    exact_seconds = time.process_time() - start
    start = time.process_time()
    fast = local_fast_marching_distances(v, f, radius)
    fast_seconds = time.process_time() - start
    row: dict[str, object] = {"shape": path.stem, "vertices": simplified.n_vertices,
                              "exact_s": exact_seconds, "fast_s": fast_seconds,
                              "speed-up": exact_seconds / fast_seconds}
    row.update(distance_errors(fast, exact))
    eigen = {}
    for distance in ("exact", "fast-marching"):
        eigen[distance] = setup.shape(ctx).context.eigenpairs("meshlp", 21, setup.meshlp_time_factor,
                                                              setup.meshlp_cutoff, distance).values[1:]
    row["eigenvalue_difference"] = float(np.abs(eigen["fast-marching"] / eigen["exact"] - 1.0).max())
    row["eigenvalues"] = {k: val.tolist() for k, val in eigen.items()}
    registry = default_registry()
    for name in ("HK1", "HK2"):
        detectors = {d: registry.create("detector", name, {"meshlp_distance": d}) for d in ("exact", "fast-marching")}
        found = {d: det.detect_simplified(ctx) for d, det in detectors.items()}
        agreement = points_agreement(found["exact"], found["fast-marching"], setup.shape(ctx).context.adjacency)
        for key, value in agreement.items():
            row[f"{name}_{key}"] = value
        projected = {d: det.detect(mesh, ctx) for d, det in detectors.items()}
        row[f"{name}_displacement_R"] = largest_displacement(ctx, projected["exact"], projected["fast-marching"])
    return row


def pose_changes(rows: dict[str, dict[str, object]]) -> None:
    """(c) the largest relative change of the first 20 eigenvalues between the two shapes of each pose pair."""
    print("\n(c) pose pairs: largest change of the first 20 nonzero eigenvalues")
    for a, b in (("michael1", "michael2"), ("victoria0", "victoria1")):
        if a not in rows or b not in rows:
            continue
        cells = []
        for distance in ("exact", "fast-marching"):
            ea, eb = (np.asarray(rows[s]["eigenvalues"][distance]) for s in (a, b))
            cells.append(f"{distance} {100 * np.abs(ea / eb - 1).max():.2f}%")
        setup = HeatKernelSetup()
        cot = [setup.shape(ShapeContext(read_mesh(TOSCA / f"{s}.off"))).context.eigenpairs("cotangent", 21).values[1:]
               for s in (a, b)]
        cells.append(f"cotangent {100 * np.abs(cot[0] / cot[1] - 1).max():.2f}%")
        print(f"  {a}/{b}: " + ", ".join(cells))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shapes", default="", help="comma-separated TOSCA names (default: every file in TOSCA)")
    parser.add_argument("--data", type=Path, help="a generated data set: its strength-5 shapes are measured too")
    parser.add_argument("--poses", action="store_true", help="(c): the pose pairs' eigenvalue changes")
    parser.add_argument("--json", type=Path, help="write every row here")
    args = parser.parse_args()
    names = [s for s in args.shapes.split(",") if s] or sorted(p.stem for p in TOSCA.glob("*.off"))
    paths = [TOSCA / f"{name}.off" for name in names]
    if args.data:
        paths += sorted(p for p in (args.data / "shapes").glob("*.5.*") if p.suffix in (".off", ".gz"))
    rows = {}
    header = (f"{'shape':24} {'n':>6} {'exact s':>8} {'fmm s':>6} {'ratio':>6} {'median':>7} {'mean':>7} "
              f"{'max':>7} {'member':>7} {'eig':>6}  HK1: n exact/fmm, same, near, moved/R  HK2: the same")
    print(header)
    for path in paths:
        row = measure(path)
        rows[str(row["shape"])] = row
        verdict = "ok" if row["eigenvalue_difference"] <= EIGENVALUE_TOLERANCE else "OVER"
        print(f"{row['shape']:24} {row['vertices']:6d} {row['exact_s']:8.2f} {row['fast_s']:6.2f} "
              f"{row['speed-up']:6.1f} {100 * row['median_error']:6.3f}% {100 * row['mean_signed_error']:+6.3f}% "
              f"{100 * row['max_error']:6.2f}% {100 * row['membership_change']:6.2f}% "
              f"{100 * row['eigenvalue_difference']:5.2f}% {verdict:4}"
              + "".join(f"  {row[f'{d}_count_exact']:3d}/{row[f'{d}_count_fast']:<3d} {row[f'{d}_same_vertex']:.2f} "
                        f"{row[f'{d}_within_one_edge']:.2f} {row[f'{d}_displacement_R']:5.2f}" for d in ("HK1", "HK2")),
              flush=True)
    ratios = [r["speed-up"] for r in rows.values()]
    print(f"\nspeed-up (exact / fast marching, CPU s): median {np.median(ratios):.1f}, "
          f"min {min(ratios):.1f}, max {max(ratios):.1f} over {len(rows)} shapes")
    if args.poses:
        pose_changes(rows)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
