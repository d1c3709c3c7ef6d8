"""One HK1 unit end to end, the current code against the previous kernels, in the same run (issue 20).

For each shape (a TOSCA file, or ``null.class.strength``: the transformation applied to the null
shape with seed 20100301, as ``benchmarks/bench_dhk_spectrum.py`` makes it), ``--repeats`` times
alternating, on a fresh ``ShapeContext`` each time and one BLAS thread: the CPU seconds
(``time.process_time``) of the registry's HK1 ``detect(mesh, ctx)`` (simplification, MeshLP
operator, K = 100 eigensolve, 2-ring maxima, projection) with the current code ("new") and with
the MeshLP operator of ``benchmarks/hk1_previous.py`` ("old": the fast-marching propagation with a
``heapq`` heap, scipy's sparse symmetrisation and products), and of the MeshLP operator alone
both ways. Prints the medians, their ratios (old / new), and the equality figures of the last
repeat: HK1 and HK2 points identical, the largest difference of the MeshLP stiffness relative to
its largest entry, of the eigenvalues (relative) and of the eigenvectors. Both compiled kernels
are loaded (numba) on a small mesh before any timing.

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_hk1_unit.py [--shapes cat0 michael1 ...] [--repeats 3]

No disk cache is used. ``--profile`` prints, instead, where one HK1 unit's time goes (cProfile,
process-time clock) on each shape, with the current code (or, with ``--profile-previous``, the
previous operator). ``--check`` only tells whether the operator and its eigenpairs are the previous
ones bit for bit (no timing; quick, for many shapes).

``--versus-eigensolve [REV]`` compares, instead, the eigensolver of git revision ``REV`` (read with
``git show``, default ``EIGENSOLVE_REV``) with the current one, the operator being the current one:
the HK1 unit and the K = 100 eigensolve alone, medians of ``--repeats`` alternating; HK1 and HK2 points
identical or not, the largest eigenvalue (relative) and eigenvector differences, each solver's largest
residual ``|OP y - theta y| / theta`` (the bound is ``spectrum.TOLERANCE``), and SHK1's and SHK2's
descriptors' largest difference relative to their largest value.

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_hk1_unit.py --versus-eigensolve [--repeats 3]
"""

from __future__ import annotations

import argparse
import cProfile
import inspect
import pstats
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import hk1_previous  # noqa: E402
from bench_dhk_spectrum import baseline_spectrum, load  # noqa: E402

from shrecbench.core import Eigenpairs, Laplacian, ShapeContext, default_registry  # noqa: E402
from shrecbench.core.geometry import laplacian, spectrum  # noqa: E402
from shrecbench.plugins.heat_kernel.keys import HeatKernelSetup, SimplifiedShape  # noqa: E402
from shrecbench.testing.shapes import icosphere  # noqa: E402

SHAPES = ("cat0", "michael1", "michael1.noise.3", "victoria0.holes.3")
CURRENT = laplacian.meshlp_stiffness

PARTS = {
    "simplification (pymeshlab)": (("simplify.py", "simplify_mesh"),),
    "fast marching: propagations": (("fast_marching.py", "propagate_from_every_vertex"),
                                    ("hk1_previous.py", "propagate_from_every_vertex")),
    "fast marching: the rest": (("fast_marching.py", "local_fast_marching_distances"),
                                ("hk1_previous.py", "local_fast_marching_distances")),
    "MeshLP assembly": (("laplacian.py", "meshlp_stiffness"), ("hk1_previous.py", "previous_meshlp_stiffness")),
    "eigensolve: factor": (("spectrum.py", "shifted_factor"),),
    "eigensolve: block solves": (("spectrum.py", "solve"),),
    "eigensolve: eigh of the Lanczos matrix": (("_linalg.py", "eigh"),),
    "eigensolve: the rest": (("spectrum.py", "laplacian_eigenpairs"),),
    "simplified copy: maps, area": (("keys.py", "compute", inspect.getsourcelines(SimplifiedShape.compute)[1]),),
}
"""Parts of the profile: the cumulative time of these functions (file, name[, first line]), nested ones subtracted."""


def hk1(mesh, old: bool) -> tuple[float, ShapeContext, np.ndarray]:  # type: ignore[no-untyped-def]
    """CPU seconds of one HK1 unit on a fresh context, its context and points."""
    laplacian.meshlp_stiffness = hk1_previous.previous_meshlp_stiffness if old else CURRENT
    try:
        ctx = ShapeContext(mesh)
        start = time.process_time()
        points = default_registry().create("detector", "HK1").detect(mesh, ctx)
        return time.process_time() - start, ctx, points
    finally:
        laplacian.meshlp_stiffness = CURRENT


def operator_seconds(vertices: np.ndarray, faces: np.ndarray, old: bool) -> float:
    t = laplacian.meshlp_time(vertices, faces)
    build = hk1_previous.previous_meshlp_stiffness if old else CURRENT
    start = time.process_time()
    build(vertices, faces, t)
    return time.process_time() - start


def derived(ctx: ShapeContext) -> ShapeContext:
    """The context of HK1's simplified area-1 copy (already computed on ``ctx``)."""
    return HeatKernelSetup().shape(ctx).context


def equality(old: ShapeContext, new: ShapeContext, mesh) -> dict[str, object]:  # type: ignore[no-untyped-def]
    hk2 = default_registry().create("detector", "HK2")
    so, _ = derived(old).get(Laplacian("meshlp"))
    sn, _ = derived(new).get(Laplacian("meshlp"))
    eo, en = derived(old).get(Eigenpairs("meshlp", 100)), derived(new).get(Eigenpairs("meshlp", 100))
    return {
        "hk2_old": hk2.detect(mesh, old), "hk2_new": hk2.detect(mesh, new),
        "operator": float(abs(so - sn).max() / abs(so).max()),
        "eigenvalues": float(np.max(np.abs(eo.values[1:] - en.values[1:]) / np.abs(eo.values[1:]))),
        "vectors": float(np.abs(eo.vectors - en.vectors).max()),
    }


def compare(name: str, repeats: int) -> dict[str, float]:
    mesh = load(name)
    times: dict[str, list[float]] = {"old": [], "new": [], "op_old": [], "op_new": []}
    for _ in range(repeats):
        for way in ("old", "new"):
            seconds, ctx, points = hk1(mesh, way == "old")
            times[way].append(seconds)
            if way == "old":
                old_ctx, old_points = ctx, points
            else:
                new_ctx, new_points = ctx, points
        d = derived(new_ctx).mesh
        for way in ("old", "new"):
            times["op_" + way].append(operator_seconds(d.vertices, d.faces, way == "old"))
    eq = equality(old_ctx, new_ctx, mesh)
    med = {k: float(np.median(v)) for k, v in times.items()}
    same_hk1 = np.array_equal(old_points, new_points)
    same_hk2 = np.array_equal(eq["hk2_old"], eq["hk2_new"])
    print(f"{name:20} {med['old']:7.2f} {med['new']:7.2f} {med['old'] / med['new']:6.2f}x "
          f"{med['op_old']:7.2f} {med['op_new']:7.2f} {med['op_old'] / med['op_new']:6.2f}x "
          f"{'equal' if same_hk1 else 'DIFFER'} ({len(new_points)}) {'equal' if same_hk2 else 'DIFFER'} "
          f"({len(eq['hk2_new'])}) {eq['operator']:9.1e} {eq['eigenvalues']:9.1e} {eq['vectors']:9.1e}", flush=True)
    return {"ratio": med["old"] / med["new"], "saved": med["old"] - med["new"]}


def check(name: str) -> None:
    """Whether the MeshLP operator and its K = 100 eigenpairs of the shape's simplified copy are the previous ones bit for bit."""

    simplified = HeatKernelSetup().shape(ShapeContext(load(name))).mesh
    v, f = simplified.vertices, simplified.faces
    t = laplacian.meshlp_time(v, f)
    old, old_mass = hk1_previous.previous_meshlp_stiffness(v, f, t)
    new, new_mass = CURRENT(v, f, t)
    old.sort_indices()
    same = (old.shape == new.shape and np.array_equal(old.indptr, new.indptr)
            and np.array_equal(old.indices, new.indices) and np.array_equal(old.data, new.data)
            and (old_mass != new_mass).nnz == 0)
    old_values, old_vectors = spectrum.laplacian_eigenpairs(old, old_mass, 100)
    new_values, new_vectors = spectrum.laplacian_eigenpairs(new, new_mass, 100)
    print(f"{name:24} operator {'identical' if same else 'DIFFERS'} ({new.nnz} entries), eigenvalues "
          f"{'identical' if np.array_equal(old_values, new_values) else 'DIFFER'}, eigenvectors "
          f"{'identical' if np.array_equal(old_vectors, new_vectors) else 'DIFFER'}", flush=True)


def profile(name: str, old: bool = False) -> None:
    """Where one HK1 unit's CPU time goes (cProfile, process-time clock), the current code or the previous operator."""
    mesh = load(name)
    ctx = ShapeContext(mesh)
    profiler = cProfile.Profile(time.process_time)
    laplacian.meshlp_stiffness = hk1_previous.previous_meshlp_stiffness if old else CURRENT
    try:
        start = time.process_time()
        profiler.enable()
        points = default_registry().create("detector", "HK1").detect(mesh, ctx)
        profiler.disable()
        total = time.process_time() - start
    finally:
        laplacian.meshlp_stiffness = CURRENT
    stats = pstats.Stats(profiler).stats

    def cumulative(where: tuple[tuple, ...]) -> float:
        return sum(row[3] for (path, line, fn), row in stats.items()
                   if any(fn == place[1] and path.endswith(place[0]) and (len(place) == 2 or line == place[2])
                          for place in where))

    parts = {label: cumulative(where) for label, where in PARTS.items()}
    parts["fast marching: the rest"] -= parts["fast marching: propagations"]
    parts["MeshLP assembly"] -= parts["fast marching: the rest"] + parts["fast marching: propagations"]
    parts["eigensolve: the rest"] -= (parts["eigensolve: factor"] + parts["eigensolve: block solves"]
                                      + parts["eigensolve: eigh of the Lanczos matrix"])
    parts["simplified copy: maps, area"] -= parts["simplification (pymeshlab)"]
    parts["other (rings, maxima, HKS, projection, keys)"] = total - sum(parts.values())
    print(f"\n{name} ({mesh.n_vertices} vertices, {'previous' if old else 'current'} operator): HK1 {len(points)} "
          f"points, {total:.2f} CPU s under cProfile")
    for label, seconds in parts.items():
        print(f"  {label:45} {seconds:6.3f}  {100 * seconds / total:5.1f}%")


EIGENSOLVE_REV = "7466b0b8b1d99df6bd8ba289ca7c9727a0ed5b7d"
"""``--versus-eigensolve``'s default: the solver before convergence tests were skipped and the standard form was built entrywise."""


def residual_bound(stiffness, mass, values: np.ndarray, vectors: np.ndarray) -> float:  # type: ignore[no-untyped-def]
    """The largest ``|OP y - theta y| / theta`` of the nonzero pairs (the solver's test; ``OP`` its shift-inverted standard form)."""
    sqrt_mass = np.sqrt(mass.diagonal())
    sigma = spectrum.default_shift(stiffness, mass)
    factor = spectrum.shifted_factor(spectrum.scaled_shifted(stiffness.tocsr(), 1.0 / sqrt_mass, sigma))
    y = vectors[:, 1:] * sqrt_mass[:, None]
    theta = 1.0 / (values[1:] - sigma)
    return float(np.max(np.linalg.norm(factor.solve(y) - y * theta, axis=0) / theta))


def versus_eigensolve(name: str, repeats: int, old_spectrum) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """One HK1 unit and its eigensolve with ``old_spectrum``'s ``laplacian_eigenpairs`` against the current one."""
    mesh = load(name)
    current = spectrum.laplacian_eigenpairs
    times: dict[str, list[float]] = {"old": [], "new": [], "eig_old": [], "eig_new": []}
    ctxs, points = {}, {}
    for repeat in range(repeats):
        for way in ("old", "new") if repeat % 2 == 0 else ("new", "old"):
            spectrum.laplacian_eigenpairs = old_spectrum.laplacian_eigenpairs if way == "old" else current
            try:
                seconds, ctxs[way], points[way] = hk1(mesh, False)
            finally:
                spectrum.laplacian_eigenpairs = current
            times[way].append(seconds)
        stiffness, mass = derived(ctxs["new"]).get(Laplacian("meshlp"))
        for way in ("old", "new") if repeat % 2 == 0 else ("new", "old"):
            solve = old_spectrum.laplacian_eigenpairs if way == "old" else current
            start = time.process_time()
            solve(stiffness, mass, 100)
            times["eig_" + way].append(time.process_time() - start)
    med = {k: float(np.median(v)) for k, v in times.items()}
    eo, en = (derived(ctxs[way]).get(Eigenpairs("meshlp", 100)) for way in ("old", "new"))
    registry = default_registry()
    hk2 = [registry.create("detector", "HK2").detect(mesh, ctxs[way]) for way in ("old", "new")]
    descriptors = []
    for setting, found in (("SHK1", points), ("SHK2", {"old": hk2[0], "new": hk2[1]})):
        d_old, d_new = (registry.create("descriptor", setting).describe(mesh, ctxs[way], found[way]) for way in ("old", "new"))
        descriptors.append(float(np.abs(d_old - d_new).max() / np.abs(d_old).max()))
    row = {
        "ratio": med["old"] / med["new"], "saved": med["old"] - med["new"], "eig_ratio": med["eig_old"] / med["eig_new"],
        "eigenvalues": float(np.max(np.abs(eo.values[1:] - en.values[1:]) / np.abs(eo.values[1:]))),
        "vectors": float(np.abs(eo.vectors - en.vectors).max()),
        "residual_old": residual_bound(stiffness, mass, eo.values, eo.vectors),
        "residual_new": residual_bound(stiffness, mass, en.values, en.vectors),
    }
    same_hk1, same_hk2 = np.array_equal(points["old"], points["new"]), np.array_equal(*hk2)
    print(f"{name:20} {med['old']:7.2f} {med['new']:7.2f} {row['ratio']:6.2f}x {med['eig_old']:7.2f} {med['eig_new']:7.2f} "
          f"{row['eig_ratio']:6.2f}x {'equal' if same_hk1 else 'DIFFER'} ({len(points['new'])}) "
          f"{'equal' if same_hk2 else 'DIFFER'} ({len(hk2[1])}) {row['eigenvalues']:9.1e} {row['vectors']:9.1e} "
          f"{row['residual_old']:9.1e} {row['residual_new']:9.1e} {descriptors[0]:9.1e} {descriptors[1]:9.1e}", flush=True)
    return row


def warm() -> None:
    """Load (or compile) both ways' numba kernels, and import pymeshlab, igl and CHOLMOD, off the clock."""
    small = icosphere(3)
    for old in (False, True):
        build = hk1_previous.previous_meshlp_stiffness if old else CURRENT
        build(small.vertices, small.faces, laplacian.meshlp_time(small.vertices, small.faces))
    mesh = load("cat0")
    from dataclasses import replace

    replace(default_registry().create("detector", "HK1"), max_vertices=1500).detect(mesh, ShapeContext(mesh))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--shapes", nargs="*", default=list(SHAPES))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--profile-previous", action="store_true", help="with --profile: the previous operator")
    parser.add_argument("--check", action="store_true", help="only: operator and eigenpairs bit for bit, no timing")
    parser.add_argument("--versus-eigensolve", nargs="?", const=EIGENSOLVE_REV, metavar="REV",
                        help=f"the eigensolver at git revision REV (default {EIGENSOLVE_REV}) against the current one")
    args = parser.parse_args()
    warm()
    if args.versus_eigensolve:
        print("CPU seconds, medians of", args.repeats, f"alternating repeats (old = the eigensolver at {args.versus_eigensolve})")
        print(f"{'shape':20} {'HK1 old':>7} {'new':>7} {'ratio':>7} {'eig old':>7} {'new':>7} {'ratio':>7} "
              f"HK1 points  HK2 points  {'eigval':>9} {'vectors':>9} {'resid old':>9} {'new':>9} {'SHK1':>9} {'SHK2':>9}")
        old_spectrum = baseline_spectrum(args.versus_eigensolve)
        rows = [versus_eigensolve(name, args.repeats, old_spectrum) for name in args.shapes]
        for key, label in (("ratio", "HK1 unit"), ("eig_ratio", "eigensolve")):
            ratios = [row[key] for row in rows]
            print(f"{label} speed-up: median {np.median(ratios):.3f}x (range {min(ratios):.3f}-{max(ratios):.3f})")
        print(f"median {np.median([row['saved'] for row in rows]):.2f} CPU s saved a HK1 unit")
        return
    if args.check:
        for name in args.shapes:
            check(name)
        return
    if args.profile:
        for name in args.shapes:
            profile(name, args.profile_previous)
        return
    print("CPU seconds, medians of", args.repeats, "alternating repeats (old = benchmarks/hk1_previous.py's operator)")
    print(f"{'shape':20} {'HK1 old':>7} {'new':>7} {'ratio':>7} {'op old':>7} {'new':>7} {'ratio':>7} "
          f"HK1 points  HK2 points  {'operator':>9} {'eigval':>9} {'vectors':>9}")
    rows = [compare(name, args.repeats) for name in args.shapes]
    ratios = [row["ratio"] for row in rows]
    print(f"HK1 unit speed-up: median {np.median(ratios):.2f}x (range {min(ratios):.2f}-{max(ratios):.2f}), "
          f"median {np.median([row['saved'] for row in rows]):.2f} CPU s saved a shape")


if __name__ == "__main__":
    main()
