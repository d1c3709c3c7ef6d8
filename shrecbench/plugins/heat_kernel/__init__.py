"""Heat-kernel methods of SHREC'10: detectors HK1, HK2; descriptors SHK1, SHK2, DHK1, DHK2, DHK3.

Every setting is a preset of one of four registered methods:

* ``hks-maxima`` (:class:`~.detectors.HeatKernelDetector`) -- HK1 (2-ring maxima of ``h_0.1``), HK2 (persistent maxima);
* ``sparse-hks`` (:class:`~.descriptors.SparseHKS`) -- SHK1 on HK1's points, SHK2 on HK2's;
* ``dense-hks`` (:class:`~.descriptors.DenseHKS`) -- DHK1 (cotangent), DHK2 (linear FEM);
* ``si-hks`` (:class:`~.descriptors.ScaleInvariantHKS`) -- DHK3.

HK1, HK2, SHK1 and SHK2 share one simplified area-1 mesh and one MeshLP spectrum through the keys
of :mod:`.keys`; DHK1 and DHK3 share the cotangent spectrum of the full mesh with any other plugin
asking the context for it. The numerical kernels are in :mod:`.kernels`. Choices where the paper
is silent are documented in ``docs/methods/heat_kernel.md``.
"""

from __future__ import annotations

from shrecbench.core import Preset, hookimpl

from .descriptors import DENSE_PARAMS, SI_PARAMS, SPARSE_PARAMS, DenseHKS, ScaleInvariantHKS, SparseHKS
from .detectors import DETECTOR_PARAMS, HeatKernelDetector

__all__ = ["DenseHKS", "HeatKernelDetector", "ScaleInvariantHKS", "SparseHKS"]


VERSION = "1"
"""The heat-kernel methods' version: bump it when their output changes (stored results are then recomputed)."""

MESHLP_VERSION = "2"
"""The version of the methods on the MeshLP spectrum (HK1, HK2, SHK1, SHK2); 2: its local geodesics by
fast marching (``meshlp_distance="fast-marching"``) instead of exact MMP propagation."""


@hookimpl
def shrecbench_register_detectors(register):  # type: ignore[no-untyped-def]
    register(
        "hks-maxima",
        HeatKernelDetector,
        summary="heat kernel features: maxima of h_t(x,x) on the simplified area-1 mesh (MeshLP)",
        version=MESHLP_VERSION,
        params=DETECTOR_PARAMS,
        presets={
            "HK1": Preset({"selection": "ring"},
                          summary="heat kernel features: 2-ring maxima of h_0.1(x,x) on the simplified area-1 mesh (MeshLP)"),
            "HK2": Preset({"selection": "persistence"},
                          summary="heat kernel features: maxima of h_0.1(x,x) with 0-dim persistence above alpha = 0.1"),
        },
    )


@hookimpl
def shrecbench_register_descriptors(register):  # type: ignore[no-untyped-def]
    register(
        "sparse-hks",
        SparseHKS,
        summary="sparse HKS at 100 log-sampled times on detected points (MeshLP, simplified area-1 mesh)",
        version=MESHLP_VERSION,
        params=SPARSE_PARAMS,
        detector="HK1",
        presets={
            name: Preset({}, detector=detector, summary=f"sparse HKS at 100 log-sampled times on the {detector} "
                                                        "points (MeshLP, simplified area-1 mesh)")
            for name, detector in (("SHK1", "HK1"), ("SHK2", "HK2"))
        },
    )
    register(
        "dense-hks",
        DenseHKS,
        summary="dense HKS, K = 100, t = 1024 ... 4096 (6 times)",
        version=VERSION,
        params=DENSE_PARAMS,
        presets={
            "DHK1": Preset({"laplacian": "cotangent"},
                           summary="dense HKS, cotangent weights, K = 100, t = 1024 ... 4096 (6 times)"),
            "DHK2": Preset({"laplacian": "fem"},
                           summary="dense HKS, linear FEM (consistent mass), K = 100, t = 1024 ... 4096 (6 times)"),
        },
    )
    register(
        "si-hks",
        ScaleInvariantHKS,
        summary="dense scale-invariant HKS: |FFT diff log h(2^tau)|, tau = 1..25 step 1/16, 6 frequencies",
        version=VERSION,
        params=SI_PARAMS,
        presets={"DHK3": Preset({"laplacian": "cotangent"},
                                summary="dense scale-invariant HKS: |FFT diff log h(2^tau)|, tau = 1..25 step 1/16, "
                                        "6 frequencies")},
    )
