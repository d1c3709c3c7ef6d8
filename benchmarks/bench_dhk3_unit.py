"""DHK3's unit (SI-HKS of every vertex from the shared cotangent spectrum), the current kernel against the previous one (issue 20).

The spectrum is computed once per shape and not timed (DHK1 shares it). For each shape, ``--repeats``
times alternating, one BLAS thread: the CPU seconds of DHK3's ``describe`` of every vertex with the
current ``kernels.scale_invariant_hks`` ("new": the real FFT) and with the previous one ("old": the
complex FFT of the log-HKS differences), their medians and ratio, and the largest difference of the
descriptors relative to their largest value.

    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/bench_dhk3_unit.py [--shapes cat0 michael1 ...] [--repeats 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_dhk_spectrum import load  # noqa: E402

from shrecbench.core import ShapeContext, default_registry  # noqa: E402
from shrecbench.plugins.heat_kernel import kernels  # noqa: E402

SHAPES = ("cat0", "michael1", "victoria0", "michael1.holes.3")
CURRENT = kernels.scale_invariant_hks


def previous_scale_invariant_hks(hks: np.ndarray, n_frequencies: int = 6) -> np.ndarray:
    """The kernel before issue 20's DHK3 round: magnitudes of the complex FFT."""
    derivative = np.diff(np.log(np.asarray(hks, dtype=np.float64)), axis=1)
    return np.abs(np.fft.fft(derivative, axis=1)[:, :n_frequencies])


def describe(mesh, ctx: ShapeContext, old: bool) -> tuple[float, np.ndarray]:  # type: ignore[no-untyped-def]
    kernels.scale_invariant_hks = previous_scale_invariant_hks if old else CURRENT
    try:
        start = time.process_time()
        out = default_registry().create("descriptor", "DHK3").describe(mesh, ctx, None)
        return time.process_time() - start, out
    finally:
        kernels.scale_invariant_hks = CURRENT


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--shapes", nargs="*", default=list(SHAPES))
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print("CPU seconds of DHK3's describe (every vertex), medians of", args.repeats, "alternating repeats")
    ratios = []
    for name in args.shapes:
        mesh = load(name)
        ctx = ShapeContext(mesh)
        ctx.eigenpairs("cotangent", 100)
        seconds: dict[bool, list[float]] = {True: [], False: []}
        out = {}
        for repeat in range(args.repeats):
            for old in (True, False) if repeat % 2 == 0 else (False, True):
                elapsed, out[old] = describe(mesh, ctx, old)
                seconds[old].append(elapsed)
        before, after = float(np.median(seconds[True])), float(np.median(seconds[False]))
        ratios.append(before / after)
        difference = float(np.abs(out[True] - out[False]).max() / np.abs(out[True]).max())
        print(f"{name:22} {mesh.n_vertices:6d} vertices  old {before:.3f}  new {after:.3f}  ratio {before / after:.2f}x  "
              f"descriptors {difference:.1e}", flush=True)
    print(f"DHK3 describe speed-up: median {np.median(ratios):.2f}x (range {min(ratios):.2f}-{max(ratios):.2f})")


if __name__ == "__main__":
    main()
