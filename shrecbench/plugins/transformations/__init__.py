"""The nine transformation classes of SHREC'10 (section 2 of the paper), one module each.

Each class is registered under its name in :data:`shrecbench.core.bench.dataset.CLASSES`; its
``apply(null, strength, rng, ctx, poses)`` returns the transformed mesh with its ground truth
both ways. The numerical work is in :mod:`.kernels`; the choices where the paper is silent are
documented in ``docs/transformations.md``.
"""

from __future__ import annotations

from shrecbench.core import hookimpl

from . import holes, isometry, localscale, microholes, noise, sampling, scale, shotnoise, topology

VERSION = "1.1"
"""Version of the transformation algorithms; recorded in every data set's manifest."""

CLASSES = {
    "isometry": (isometry.Isometry, isometry),
    "topology": (topology.Topology, topology),
    "holes": (holes.Holes, holes),
    "microholes": (microholes.MicroHoles, microholes),
    "scale": (scale.Scale, scale),
    "localscale": (localscale.LocalScale, localscale),
    "sampling": (sampling.Sampling, sampling),
    "noise": (noise.Noise, noise),
    "shotnoise": (shotnoise.ShotNoise, shotnoise),
}


@hookimpl
def shrecbench_register_transformations(register):  # type: ignore[no-untyped-def]
    for name, (factory, module) in CLASSES.items():
        register(name, factory, summary=module.SUMMARY, params=module.PARAMS, version=VERSION)
