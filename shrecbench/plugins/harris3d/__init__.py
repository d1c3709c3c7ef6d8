"""3D Harris interest points (Sipiran & Bustos 2010): the ``harris3d`` method and its SHREC'10
settings H1, H2 and H3.

This module registers them. The numerical work is in :mod:`.kernels` (and :mod:`.compiled`), the
detector in :mod:`.detector`. Two keys (:mod:`.keys`) share the expensive parts between settings on
one shape: :class:`~.keys.LocalQuadrics` (neighbourhoods, PCA frames and quadric fits) and
:class:`~.keys.HarrisResponse` (the response of every vertex), so H2 and H3, which differ only in
their selection, compute the response once. See ``docs/methods/harris3d.md``.
"""

from __future__ import annotations

from shrecbench.core import Preset, hookimpl

from .detector import PARAMS, SETTINGS, Harris3D

__all__ = ["Harris3D"]


VERSION = "1"
"""The algorithm's version: bump it when the detected points change (stored results are then recomputed)."""


@hookimpl
def shrecbench_register_detectors(register):  # type: ignore[no-untyped-def]
    register("harris3d", Harris3D, summary="3D Harris operator on local quadric fits (Sipiran & Bustos 2010)",
             version=VERSION, params=PARAMS,
             presets={name: Preset(preset, summary=f"Harris 3D, SHREC'10 setting: {summary}")
                      for name, (summary, preset) in SETTINGS.items()})
