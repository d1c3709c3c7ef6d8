"""The pluggy hook specifications of shrecbench.

A plugin is a module (or any object) that implements some of these hooks, decorated with
:data:`hookimpl`, and is listed under the entry-point group ``shrecbench``::

    [project.entry-points.shrecbench]
    my_method = "my_package.plugin"

Each hook receives a ``register`` callable; call it once per name you provide::

    @shrecbench.hookimpl
    def shrecbench_register_detectors(register):
        register("my-detector", MyDetector, summary="...", params=[Param(...)])

``register(name, factory, *, summary, params=(), preset=None, version=None, **metadata)``:

* ``name``: how users address it (``--detector NAME``); unique across all plugins.
* ``factory``: called as ``factory(**params)`` with validated parameters; returns an object
  satisfying the kind's protocol (:mod:`shrecbench.core.plugin.protocols`).
* ``summary``: one line for ``shrecbench list``.
* ``params``: the :class:`~shrecbench.core.plugin.params.Param` declarations the factory accepts.
* ``preset``: parameter values that define this named setting (e.g. ``H1`` is ``harris3d`` with
  a preset); they replace the declared defaults and can still be overridden by the user.
* ``version``: the method's own version (defaults to its distribution's version).
* metadata: for descriptors, ``detector=NAME`` names the detector whose points a sparse
  descriptor describes by default; leave it out (or ``None``) for a dense descriptor.
"""

from __future__ import annotations

import pluggy

PROJECT = "shrecbench"

hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def shrecbench_register_detectors(register):  # type: ignore[no-untyped-def]
    """Register feature detectors: ``register(name, factory, summary=..., params=...)``.

    A detector's ``detect(mesh, ctx)`` returns the vertex indices of the feature points.
    """


@hookspec
def shrecbench_register_descriptors(register):  # type: ignore[no-untyped-def]
    """Register descriptors: ``register(name, factory, summary=..., params=..., detector=...)``.

    A descriptor's ``describe(mesh, ctx, vertices)`` returns ``(k, d)`` floats; ``detector``
    names the detector whose points it describes by default, ``None`` for a dense descriptor.
    """


@hookspec
def shrecbench_register_transformations(register):  # type: ignore[no-untyped-def]
    """Register transformation classes: ``register(name, factory, summary=..., params=...)``.

    A transformation's ``apply(null, strength, rng, ctx, poses)`` returns a
    :class:`~shrecbench.core.plugin.protocols.TransformedShape`.
    """


@hookspec
def shrecbench_register_metrics(register):  # type: ignore[no-untyped-def]
    """Register metrics: ``register(name, factory, summary=..., params=...)``.

    A metric's ``compute(pair, null_output, shape_output)`` returns ``{name: value, ...}``;
    its ``applies_to`` is ``"detector"`` or ``"descriptor"``.
    """
