"""Spin images (Johnson & Hebert 1999): the sparse descriptor SI, on the points of SP1 by default.

Bin size, image width and support angle default to Johnson & Hebert's recommendations: bins one
mesh resolution wide, 15 x 15 bins, a 60-degree support angle. Johnson & Hebert fix the mesh
resolution of the scene; here it is a constant in TOSCA units
(:data:`.descriptor.SCENE_RESOLUTION`) times the shape's ``length_unit``, so a resampled shape
(which keeps its null shape's unit) gets the same bins as its null shape. This module registers
it; the descriptor is in :mod:`.descriptor`, the binning in :mod:`.kernels`. See
``docs/methods/spin_image.md`` and ``docs/units.md``.
"""

from __future__ import annotations

from shrecbench.core import hookimpl

from .descriptor import PARAMS, SpinImageDescriptor

__all__ = ["SpinImageDescriptor"]


VERSION = "1"
"""The algorithm's version: bump it when the descriptors change (stored results are then recomputed)."""


@hookimpl
def shrecbench_register_descriptors(register):  # type: ignore[no-untyped-def]
    register(
        "SI",
        SpinImageDescriptor,
        summary="spin images (Johnson & Hebert 1999), 15x15 bins with bilinear binning",
        version=VERSION,
        params=PARAMS,
        detector="SP1",
    )
