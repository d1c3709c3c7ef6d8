"""The nine transformation classes of SHREC'10 (section 2 of the paper), one module each.

Each class is registered under its name with its title and place in the tables; its
``apply(null, strength, rng, ctx, poses)`` returns the transformed mesh with its ground truth
both ways. The numerical work is in :mod:`.kernels`; the choices where the paper is silent are
documented in ``docs/transformations.md``.
"""

from __future__ import annotations

from shrecbench.core import hookimpl

from . import holes, isometry, localscale, microholes, noise, sampling, scale, shotnoise, topology

CLASSES = {
    "isometry": (isometry.Isometry, isometry, "Isometry", {}),
    "topology": (topology.Topology, topology, "Topology", {"welded_vertices": list}),
    "holes": (holes.Holes, holes, "Holes", {}),
    "microholes": (microholes.MicroHoles, microholes, "Micro holes", {}),
    "scale": (scale.Scale, scale, "Scale", {"scale": float}),
    "localscale": (localscale.LocalScale, localscale, "Local scale", {}),
    "sampling": (sampling.Sampling, sampling, "Sampling", {}),
    "noise": (noise.Noise, noise, "Noise", {}),
    "shotnoise": (shotnoise.ShotNoise, shotnoise, "Shot noise", {}),
}
"""Name: (factory, module, title, typed facts of its output), in the order of the paper's tables; each
module declares its class's ``SUMMARY``, ``PARAMS`` and algorithm ``VERSION``."""


@hookimpl
def shrecbench_register_transformations(register):  # type: ignore[no-untyped-def]
    for order, (name, (factory, module, title, carries)) in enumerate(CLASSES.items(), 1):
        register(name, factory, summary=module.SUMMARY, params=module.PARAMS, version=module.VERSION,
                 title=title, order=order, carries=carries)
