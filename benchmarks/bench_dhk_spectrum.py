"""DHK1/DHK2 spectra: the FEM spectrum warm-started from the cotangent one against the cold solve (issue 20).

Run by hand (about a minute per shape on one core)::

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_dhk_spectrum.py \
        [--shapes cat0 cat1 michael1 ...] [--transformed cat0.noise.3 ...] [--repeats 3] [--cotangent]

For every shape (a TOSCA file, or ``null.class.strength``: the transformation applied to the null
shape with a fixed seed) it computes the cotangent spectrum (K = 100, DHK1's) once, then times
the FEM spectrum (K = 100, DHK2's) cold (``Eigenpairs("fem", 100)``, random start block) and warm
(``start="cotangent"``: :func:`~shrecbench.core.geometry.spectrum.warm_eigenpairs` seeded with
the cotangent eigenvectors), alternating the order over ``--repeats`` rounds, in CPU seconds
(``time.process_time``; the cotangent spectrum is not counted: DHK1 and DHK3 compute it anyway).
It prints the medians, the ratio of the medians, the Lanczos basis and solves, the largest relative
difference of the nonzero eigenvalues, the largest relative residual ``|OP^2 x - rho x|_M / rho``
of the returned pairs (both must be at most 1e-9), and the largest DHK2 descriptor difference
relative to the largest descriptor value. For comparison it also evaluates the issue's cheaper
variant (Rayleigh-Ritz in the cotangent eigenvectors plus one shift-inverted block, no
convergence test): its residuals show it is not the same eigenpairs. ``--cotangent`` times DHK1's
own spectrum at other tolerances, block sizes and powers against the default, with the same
figures for DHK1's descriptors (numbers only; nothing is changed by them); ``--truncation`` times
DHK1's spectrum with K = 40 against K = 100 and compares the descriptors.

``--factorizations SHAPE ...`` times both spectra (cotangent with lumped mass, DHK1's; FEM mass,
DHK2's) with ``--baseline`` (default ``cholesky``, cholespy's CHOLMOD on the reference BLAS of its
wheel) against ``--candidate`` (default ``cholmod``, the system's CHOLMOD on its BLAS through
scikit-sparse) as the factorization of the shifted matrix, alternating, medians of ``--repeats``,
with the factor's own seconds, the largest relative difference of the first 20 and of all 99
nonzero eigenvalues, and the DHK1/DHK2 descriptor differences (``--shapes`` and ``--transformed``
can be given empty to run only these rows).

``--versus SHAPE ...`` (issue 20, the solver's implementation) times DHK1's and DHK2's spectra with
the current ``laplacian_eigenpairs`` against the one at git revision ``--baseline-rev`` (default:
the commit before the change, read with ``git show`` and run in the same process), alternating
the order over ``--repeats`` rounds, in CPU seconds; ``--cholespy`` adds the current code with
``factorization="cholesky"`` (the previous factorization) to split the gain between the
iteration and the factorization. Per shape and spectrum it prints the medians, the ratio of the
medians, the Lanczos basis, the largest relative difference of the 99 nonzero eigenvalues, the
largest residual ``|OP^2 x - rho x|_M / rho`` of each solver's pairs (both must be at most 1e-9),
and the DHK1 and DHK3 (cotangent) or DHK2 (FEM) descriptor differences relative to the largest
value; at the end, the median and range of the ratios over the shapes.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import time
import types
from pathlib import Path

import numpy as np
import scipy.linalg as la

from shrecbench.core import ShapeContext, default_registry, read_mesh
from shrecbench.core.geometry import laplacian, spectrum
from shrecbench.plugins.heat_kernel import kernels
from shrecbench.plugins.heat_kernel.descriptors import time_scale

TOSCA = Path(os.environ.get("SHRECBENCH_TOSCA", Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "tosca"))
SHAPES = ("cat0", "cat1", "michael1", "michael2", "victoria0", "victoria1")
TRANSFORMED = ("cat0.noise.3", "cat0.sampling.3", "michael1.holes.3", "victoria0.localscale.3")
SEED = 20100301
BASELINE_REV = "0fedc381ab4da0908233adb927016f3715b24fca"
"""The solver before the in-place, fewer-``M``-products iteration and the simplicial CHOLMOD default."""


def load(name: str):  # type: ignore[no-untyped-def]
    """A TOSCA mesh, or ``null.class.strength`` made from its null shape with a fixed seed."""
    if name.count(".") != 2:
        return read_mesh(TOSCA / f"{name}.off")
    null_name, klass, strength = name.split(".")
    null = read_mesh(TOSCA / f"{null_name}.off")
    transformation = default_registry().create("transformation", klass)
    return transformation.apply(null, int(strength), np.random.default_rng(SEED), ShapeContext(null), ()).mesh


def residuals(stiffness, mass, values: np.ndarray, vectors: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """``|OP^2 x - rho x|_M / rho`` of every nonzero pair, OP the default shift-inverted operator (the solver's test)."""
    sigma = spectrum.default_shift(stiffness, mass)
    factor = spectrum.ShiftedCholesky(stiffness - sigma * mass)
    x = vectors[:, values > 1e-8 * values[-1]]
    w = factor.solve(mass @ factor.solve(mass @ x))
    rho = np.einsum("ij,ij->j", x, mass @ w)
    r = w - x * rho
    return np.sqrt(np.einsum("ij,ij->j", r, mass @ r)) / rho


def one_step(stiffness, mass, start: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """The issue's variant: Rayleigh-Ritz of ``(S, M)`` in ``span[V, OP^2 V]``, no convergence test."""
    sigma = spectrum.default_shift(stiffness, mass)
    factor = spectrum.ShiftedCholesky(stiffness - sigma * mass)
    w = factor.solve(mass @ factor.solve(mass @ start))
    q = np.hstack([start, w])
    gram = q.T @ (mass @ q)
    d, u = np.linalg.eigh(0.5 * (gram + gram.T))
    keep = d > 1e-12 * d[-1]
    q = q @ (u[:, keep] / np.sqrt(d[keep]))
    a = q.T @ (stiffness @ q)
    values, y = la.eigh(0.5 * (a + a.T), subset_by_index=[0, k - 1])
    return values, q @ y


def dhk(ctx: ShapeContext, name: str, values: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """The DHK setting's descriptor of every vertex from a given spectrum (as ``DenseHKS.describe``)."""
    method = default_registry().create("descriptor", name)
    return kernels.heat_kernel_signature(values, vectors, method.times(ctx)) * time_scale(ctx, method.times_unit)


def relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def eigen_difference(a: np.ndarray, b: np.ndarray) -> float:
    nonzero = b > 1e-8 * b[-1]
    return float(np.max(np.abs(a[nonzero] - b[nonzero]) / b[nonzero]))


def timed(call, *args, **kwargs):  # type: ignore[no-untyped-def]
    """``(CPU seconds, call(*args, **kwargs))``."""
    start = time.process_time()
    out = call(*args, **kwargs)
    return time.process_time() - start, out


def fem_row(name: str, repeats: int) -> None:
    mesh = load(name)
    ctx = ShapeContext(mesh)
    v, f = mesh.vertices, mesh.faces
    stiffness, lumped, fem = laplacian.cotangent_stiffness(v, f), laplacian.lumped_mass(v, f), laplacian.fem_mass(v, f)
    cot_seconds, (cot_values, cot_vectors) = timed(spectrum.laplacian_eigenpairs, stiffness, lumped, 100)
    cold_t, warm_t, stats = [], [], {"cold": {}, "warm": {}}
    for round_ in range(repeats):
        order = ("cold", "warm") if round_ % 2 == 0 else ("warm", "cold")
        for which in order:
            if which == "cold":
                seconds, cold = timed(spectrum.laplacian_eigenpairs, stiffness, fem, 100, stats=stats["cold"])
                cold_t.append(seconds)
            else:
                seconds, warm = timed(spectrum.warm_eigenpairs, stiffness, fem, 100, cot_vectors, stats=stats["warm"])
                warm_t.append(seconds)
    step_seconds, step = timed(one_step, stiffness, fem, cot_vectors, 100)
    res_cold = residuals(stiffness, fem, *cold).max()
    res_warm = residuals(stiffness, fem, *warm).max()
    res_step = residuals(stiffness, fem, *step).max()
    d_cold = dhk(ctx, "DHK2", *cold)
    print(
        f"{name:24s} {mesh.n_vertices:6d}  cot {cot_seconds:5.2f} s  fem cold {np.median(cold_t):5.2f} s "
        f"(basis {stats['cold']['basis']}, {stats['cold']['solves']} solves)  warm {np.median(warm_t):5.2f} s "
        f"(basis {stats['warm']['basis']}, {stats['warm']['solves']} solves)  warm/cold "
        f"{np.median(warm_t) / np.median(cold_t):.3f} (per round {np.median(np.array(warm_t) / np.array(cold_t)):.3f})"
    )
    print(
        f"{'':24s} warm vs cold: eigenvalues {eigen_difference(warm[0], cold[0]):.1e}, residual max cold "
        f"{res_cold:.1e} warm {res_warm:.1e}, DHK2 {relative(dhk(ctx, 'DHK2', *warm), d_cold):.1e} | one step "
        f"({step_seconds:.2f} s): eigenvalues {eigen_difference(step[0], cold[0]):.1e}, residual max "
        f"{res_step:.1e}, DHK2 {relative(dhk(ctx, 'DHK2', *step), d_cold):.1e}",
        flush=True,
    )


COTANGENT_VARIANTS = (
    {"tol": 1e-8}, {"tol": 1e-7}, {"tol": 1e-6}, {"block_size": 4}, {"block_size": 12}, {"power": 3},
    {"block_size": 4, "tol": 1e-7},
)


def cotangent_rows(name: str, repeats: int) -> None:
    mesh = load(name)
    ctx = ShapeContext(mesh)
    stiffness, lumped = laplacian.cotangent_stiffness(mesh.vertices, mesh.faces), laplacian.lumped_mass(mesh.vertices, mesh.faces)
    for variant in COTANGENT_VARIANTS:
        base_t, var_t, stats = [], [], {}
        for round_ in range(repeats):
            order = (0, 1) if round_ % 2 == 0 else (1, 0)
            for which in order:
                if which == 0:
                    seconds, base = timed(spectrum.laplacian_eigenpairs, stiffness, lumped, 100)
                    base_t.append(seconds)
                else:
                    seconds, other = timed(spectrum.laplacian_eigenpairs, stiffness, lumped, 100, stats=stats, **variant)
                    var_t.append(seconds)
        print(
            f"{name:10s} {str(variant):34s} default {np.median(base_t):5.2f} s  variant {np.median(var_t):5.2f} s  "
            f"ratio {np.median(var_t) / np.median(base_t):.3f}  basis {stats['basis']} solves {stats['solves']}  "
            f"eigenvalues {eigen_difference(other[0], base[0]):.1e}  DHK1 "
            f"{relative(dhk(ctx, 'DHK1', *other), dhk(ctx, 'DHK1', *base)):.1e}",
            flush=True,
        )


def truncation_row(name: str, repeats: int) -> None:
    """DHK1 from K = 40 cotangent pairs against K = 100 (its times weigh the pairs beyond ~30 by < e^-20)."""
    mesh = load(name)
    ctx = ShapeContext(mesh)
    stiffness, lumped = laplacian.cotangent_stiffness(mesh.vertices, mesh.faces), laplacian.lumped_mass(mesh.vertices, mesh.faces)
    seconds: dict[int, list[float]] = {100: [], 40: []}
    out, basis = {}, {}
    for round_ in range(repeats):
        for k in ((100, 40) if round_ % 2 == 0 else (40, 100)):
            stats: dict = {}
            took, out[k] = timed(spectrum.laplacian_eigenpairs, stiffness, lumped, k, stats=stats)
            seconds[k].append(took)
            basis[k] = stats["basis"]
    print(
        f"{name:10s} K = 100 {np.median(seconds[100]):5.2f} s (basis {basis[100]})  K = 40 {np.median(seconds[40]):5.2f} s "
        f"(basis {basis[40]})  ratio {np.median(seconds[40]) / np.median(seconds[100]):.3f}  DHK1 "
        f"{relative(dhk(ctx, 'DHK1', *out[40]), dhk(ctx, 'DHK1', *out[100])):.1e}",
        flush=True,
    )


def factorization_row(name: str, repeats: int, baseline: str, candidate: str) -> None:
    """DHK1's and DHK2's spectra with two factorizations of the shifted matrix (same Lanczos iteration)."""
    mesh = load(name)
    ctx = ShapeContext(mesh)
    v, f = mesh.vertices, mesh.faces
    stiffness = laplacian.cotangent_stiffness(v, f)
    for setting, mass in (("DHK1", laplacian.lumped_mass(v, f)), ("DHK2", laplacian.fem_mass(v, f))):
        seconds: dict[str, list[float]] = {baseline: [], candidate: []}
        out, stats = {}, {baseline: {}, candidate: {}}
        for round_ in range(repeats):
            for way in ((baseline, candidate) if round_ % 2 == 0 else (candidate, baseline)):
                took, out[way] = timed(spectrum.laplacian_eigenpairs, stiffness, mass, 100, stats=stats[way],
                                       factorization=way)
                seconds[way].append(took)
        base, cand = out[baseline], out[candidate]
        nonzero = base[0] > 1e-8 * base[0][-1]
        first20 = np.abs(cand[0][nonzero][:19] / base[0][nonzero][:19] - 1.0).max()
        print(
            f"{name:24s} {mesh.n_vertices:6d} {setting}  {baseline} {np.median(seconds[baseline]):5.2f} s (factor wall "
            f"{stats[baseline]['seconds_factor']:.2f})  {candidate} {np.median(seconds[candidate]):5.2f} s (factor wall "
            f"{stats[candidate]['seconds_factor']:.2f})  speed-up "
            f"{np.median(seconds[baseline]) / np.median(seconds[candidate]):.2f}  basis {stats[baseline]['basis']}/"
            f"{stats[candidate]['basis']}  eigenvalues first 20 {first20:.1e} all {eigen_difference(cand[0], base[0]):.1e}  "
            f"{setting} {relative(dhk(ctx, setting, *cand), dhk(ctx, setting, *base)):.1e}",
            flush=True,
        )


def baseline_spectrum(rev: str) -> types.ModuleType:
    """``shrecbench/core/geometry/spectrum.py`` at git revision ``rev`` as a module (it imports only numpy/scipy)."""
    root = Path(__file__).resolve().parents[1]
    source = subprocess.run(["git", "-C", str(root), "show", f"{rev}:shrecbench/core/geometry/spectrum.py"],
                            capture_output=True, text=True, check=True).stdout
    module = types.ModuleType(f"spectrum_{rev[:7]}")
    exec(compile(source, f"{rev[:7]}:spectrum.py", "exec"), module.__dict__)
    return module


class _GivenSpectrum:
    """A shape context whose ``eigenpairs`` is a given spectrum (to run a descriptor's own ``describe`` on it)."""

    def __init__(self, ctx: ShapeContext, values: np.ndarray, vectors: np.ndarray):
        self._ctx, self._spec = ctx, types.SimpleNamespace(values=values, vectors=vectors)

    def eigenpairs(self, *args, **kwargs):  # type: ignore[no-untyped-def]
        return self._spec

    def __getattr__(self, name: str):  # type: ignore[no-untyped-def]
        return getattr(self._ctx, name)


def describe(ctx: ShapeContext, name: str, values: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """The setting's descriptor of every vertex, by its own ``describe``, from a given spectrum."""
    method = default_registry().create("descriptor", name)
    return method.describe(ctx.mesh, _GivenSpectrum(ctx, values, vectors), None)


def versus_row(name: str, repeats: int, old: types.ModuleType, cholespy: bool) -> dict[str, float]:
    """DHK1's and DHK2's spectra, the current solver against ``old``'s, alternating; returns the ratios."""
    mesh = load(name)
    ctx = ShapeContext(mesh)
    v, f = mesh.vertices, mesh.faces
    stiffness = laplacian.cotangent_stiffness(v, f)
    ways = {"old": (old.laplacian_eigenpairs, {}), "new": (spectrum.laplacian_eigenpairs, {})}
    if cholespy:
        ways["new-cholespy"] = (spectrum.laplacian_eigenpairs, {"factorization": "cholesky"})
    ratios = {}
    for kind, mass, settings in (("cotangent", laplacian.lumped_mass(v, f), ("DHK1", "DHK3")),
                                 ("fem", laplacian.fem_mass(v, f), ("DHK2",))):
        seconds: dict[str, list[float]] = {way: [] for way in ways}
        out, stats = {}, {way: {} for way in ways}
        names = list(ways)
        for round_ in range(repeats):
            for way in (names if round_ % 2 == 0 else names[::-1]):
                call, extra = ways[way]
                took, out[way] = timed(call, stiffness, mass, 100, stats=stats[way], **extra)
                seconds[way].append(took)
        base = out["old"]
        ref = {setting: describe(ctx, setting, *base) for setting in settings}
        med = {way: float(np.median(seconds[way])) for way in ways}
        ratios[kind] = med["new"] / med["old"]
        parts = [f"{name:24s} {mesh.n_vertices:6d} {kind:9s} old {med['old']:5.2f} s (basis {stats['old']['basis']}, "
                 f"{stats['old']['factorization']})  residual {residuals(stiffness, mass, *base).max():.1e}"]
        for way in names[1:]:
            got = out[way]
            descriptors = " ".join(f"{s} {relative(describe(ctx, s, *got), ref[s]):.1e}" for s in settings)
            parts.append(
                f"{'':24s} {'':6s} {way:14s} {med[way]:5.2f} s (basis {stats[way]['basis']}, {stats[way]['factorization']}) "
                f"ratio {med[way] / med['old']:.3f}  eigenvalues {eigen_difference(got[0], base[0]):.1e}  residual "
                f"{residuals(stiffness, mass, *got).max():.1e}  {descriptors}"
            )
        print("\n".join(parts), flush=True)
    return ratios


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--shapes", nargs="*", default=list(SHAPES))
    parser.add_argument("--transformed", nargs="*", default=list(TRANSFORMED))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cotangent", nargs="*", default=None, help="shapes for DHK1's spectrum variants")
    parser.add_argument("--truncation", nargs="*", default=None, help="shapes for DHK1 from K = 40 against K = 100")
    parser.add_argument("--factorizations", nargs="*", default=None,
                        help="shapes for DHK1/DHK2's spectra with --baseline against --candidate factorization")
    parser.add_argument("--baseline", default="cholesky", choices=[f for f in spectrum.FACTORIZATIONS if f != "auto"])
    parser.add_argument("--candidate", default="cholmod", choices=[f for f in spectrum.FACTORIZATIONS if f != "auto"])
    parser.add_argument("--versus", nargs="*", default=None,
                        help="shapes for DHK1/DHK2's spectra, the current solver against --baseline-rev's")
    parser.add_argument("--baseline-rev", default=BASELINE_REV)
    parser.add_argument("--cholespy", action="store_true", help="with --versus: also the current code on cholespy")
    args = parser.parse_args()
    print(f"load average at start: {os.getloadavg()}")
    for name in [*args.shapes, *args.transformed]:
        fem_row(name, args.repeats)
    for name in args.cotangent or []:
        cotangent_rows(name, args.repeats)
    for name in args.truncation or []:
        truncation_row(name, args.repeats)
    for name in args.factorizations or []:
        factorization_row(name, args.repeats, args.baseline, args.candidate)
    if args.versus:
        old = baseline_spectrum(args.baseline_rev)
        ratios = [versus_row(name, args.repeats, old, args.cholespy) for name in args.versus]
        for kind in ("cotangent", "fem"):
            values = np.array([r[kind] for r in ratios])
            print(f"{kind}: new / old median {np.median(values):.3f} (range {values.min():.3f}-{values.max():.3f}) "
                  f"over {values.size} shapes")
    print(f"load average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
