"""Benchmark: where the time of MeshLP's exact local geodesics goes (issue 15).

On the simplified, area-1 copy of a TOSCA shape (the mesh HK1/HK2/SHK1/SHK2 use), times gdist's
``local_gdist_matrix`` (one exact propagation from every vertex) at fractions of MeshLP's cut-off
radius ``r = 3 sqrt(4t)``: at ``r/100`` nothing propagates, so that run is the fixed per-source
cost (the loop over every vertex after each propagation); the rest is the propagation itself.
Also times ``compute_gdist`` from one source (the per-call set-up of the mesh).

    OMP_NUM_THREADS=1 python benchmarks/bench_local_geodesics.py [--shape michael1] [--fractions 0.01,0.333,1]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from shrecbench.core import ShapeContext, read_mesh
from shrecbench.core.geometry import laplacian
from shrecbench.plugins.heat_kernel.keys import HeatKernelSetup

TOSCA = Path(os.environ.get("SHRECBENCH_TOSCA", "/work/shared/data/tosca"))


def main() -> None:
    import gdist

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shape", default="michael1")
    parser.add_argument("--fractions", default="0.01,0.333,1")
    args = parser.parse_args()
    derived = HeatKernelSetup().shape(ShapeContext(read_mesh(TOSCA / f"{args.shape}.off")))
    v = np.ascontiguousarray(derived.mesh.vertices, dtype=np.float64)
    f = np.ascontiguousarray(derived.mesh.faces, dtype=np.int32)
    n = v.shape[0]
    r = 3.0 * np.sqrt(4.0 * laplacian.meshlp_time(v, f))
    print(f"{derived.mesh!r}: MeshLP cut-off r = {r:.4g}")
    for fraction in (float(x) for x in args.fractions.split(",")):
        start = time.process_time()
        matrix = gdist.local_gdist_matrix(v, f, max_distance=fraction * r)
        seconds = time.process_time() - start
        print(f"  local_gdist_matrix at {fraction:5.3f} r: {seconds:6.2f} CPU s "
              f"({1e3 * seconds / n:.3f} ms a source, {matrix.nnz / n:.1f} pairs a source)")
    start = time.process_time()
    for source in range(20):
        gdist.compute_gdist(v, f, source_indices=np.array([source], dtype=np.int32), max_distance=r)
    print(f"  compute_gdist, one source at r: {1e3 * (time.process_time() - start) / 20:.2f} ms a call")


if __name__ == "__main__":
    main()
