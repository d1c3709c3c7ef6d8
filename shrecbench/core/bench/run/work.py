"""What a worker does with a job: :func:`run_null_job` and :func:`run_shape_job`. Each builds its registry
and shape contexts from the job alone and writes what it finishes to the results store, so a job runs
the same in this process, in a local worker process or on a cluster worker.
"""

from __future__ import annotations

import logging
import sys
from typing import TYPE_CHECKING, Any

import numpy as np

from shrecbench.core.bench.workers.announce import announce
from shrecbench.core.bench.workers.interrupts import is_own
from shrecbench.core.errors import DatasetError
from shrecbench.core.geometry.mesh import Mesh
from shrecbench.core.plugin.protocols import MethodOutput
from shrecbench.core.plugin.validate import check_descriptors, check_points
from shrecbench.core.bench.run.specs import MethodSpec, MetricSpec
from shrecbench.core.bench.run.jobs import NullJob, RunConfig, ShapeJob
from shrecbench.core.bench.run.identity import applies, null_key, pair_facts, unit_record
from shrecbench.core.bench.workers.registry import run_registry

if TYPE_CHECKING:
    from shrecbench.core.geometry.context import ShapeContext
    from shrecbench.core.plugin.registry import Registry

log = logging.getLogger(__name__)


def _error_text(exc: BaseException) -> str:
    if isinstance(exc, SystemExit):
        return f"SystemExit: the plugin called sys.exit({exc.code!r})"
    if isinstance(exc, KeyboardInterrupt):
        return "KeyboardInterrupt: raised by the plugin (not the run's Ctrl-C)"
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


class _Outputs:
    """Computes (once) the outputs of method settings on one shape; failures are remembered too."""

    def __init__(self, mesh: Mesh, ctx: "ShapeContext", registry: "Registry", config: RunConfig):
        self.mesh, self.ctx, self.registry, self.config = mesh, ctx, registry, config
        self._done: dict[MethodSpec, MethodOutput | BaseException] = {}

    def put(self, spec: MethodSpec, output: MethodOutput) -> None:
        """Use an output computed earlier (read from the store) instead of computing it."""
        self._done[spec] = output

    def get(self, spec: MethodSpec) -> MethodOutput:
        if spec not in self._done:
            try:
                self._done[spec] = self._compute(spec)
            except BaseException as exc:  # noqa: BLE001 - SystemExit, KeyboardInterrupt: the unit's failure
                if is_own(exc):
                    raise
                self._done[spec] = exc
        value = self._done[spec]
        if isinstance(value, BaseException):
            raise value
        return value

    def _compute(self, spec: MethodSpec) -> MethodOutput:
        label = f"{spec.kind} {spec.label!r} on {self.mesh.name}"
        plugin = self.registry.create(spec.kind, spec.name, self.config.setting(spec).params)
        n = self.mesh.n_vertices
        if spec.kind == "detector":
            return MethodOutput(points=check_points(plugin.detect(self.mesh, self.ctx), n, label))
        if spec.detector is None:
            values = check_descriptors(plugin.describe(self.mesh, self.ctx, None), n, label + " (dense)")
            return MethodOutput(descriptors=values, dense=True)
        try:
            points = self.get(spec.detector).points
        except BaseException as exc:  # noqa: BLE001 - get re-raises only a plugin's failure
            if is_own(exc):
                raise
            raise RuntimeError(f"its detector {spec.detector.label!r} failed: {_error_text(exc)}") from exc
        values = check_descriptors(plugin.describe(self.mesh, self.ctx, points), points.size, label)
        return MethodOutput(points=points, descriptors=values)


def peak_rss_mib() -> float | None:
    """This process's peak resident memory so far in MiB (``ru_maxrss``, monotone), ``None`` where unknown."""
    try:
        import resource
    except ImportError:  # not on Windows
        return None
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return round(peak / (2**20 if sys.platform == "darwin" else 2**10), 1)  # bytes on macOS, KiB on Linux


def _metrics(config: RunConfig, registry: "Registry") -> list[tuple[MetricSpec, Any, dict[str, Any]]]:
    settings = [config.setting(m) for m in config.metrics]
    return [(s.spec, registry.create("metric", s.spec.name, s.params), dict(s.identity)) for s in settings]


def failed_metrics(applicable: list[tuple[MetricSpec, Any, dict[str, Any]]], registry: "Registry") -> dict[str, Any]:
    """The metrics of a failed unit: each with NaN for the value its tables rank (its registered ``ranks``)."""
    return {m.name: {"params": mid["params"], "version": mid["version"],
                     "values": {registry.get("metric", m.name).facts.ranks: float("nan")}} for m, _, mid in applicable}


def _ordered(methods: tuple[MethodSpec, ...]) -> list[MethodSpec]:
    seen: list[MethodSpec] = []
    for spec in methods:
        for needed in spec.requires():
            if needed not in seen:
                seen.append(needed)
    return seen


def repeated_points(metrics: list[tuple[MetricSpec, Any, dict[str, Any]]], pair: Any, null_output: MethodOutput,
                    shape_output: MethodOutput) -> dict[str, Any] | None:
    """Which points repeat, by the first of ``metrics`` that says so (an optional ``repeated`` method; see
    :class:`~shrecbench.core.plugin.protocols.Metric`), for the unit record's ``repeated``: the metric's name,
    the null shape's points and a flag per null and per transformed-shape point (1 repeated, 0 not, -1 left
    out); ``None`` when no metric says, or the flags do not fit the points (logged)."""
    for spec, metric, _ in metrics:
        method = getattr(metric, "repeated", None)
        if method is None or null_output.points is None or shape_output.points is None:
            continue
        try:
            null_flags, shape_flags = (np.asarray(f) for f in method(pair, null_output, shape_output))
        except Exception as exc:  # noqa: BLE001 - the flags are extra: their failure does not fail the unit
            log.warning("metric %s: its repeated flags failed (%s); not kept", spec.name, _error_text(exc))
            return None
        if null_flags.shape != (len(null_output.points),) or shape_flags.shape != (len(shape_output.points),) \
                or not np.isin(null_flags, (-1, 0, 1)).all() or not np.isin(shape_flags, (-1, 0, 1)).all():
            log.warning("metric %s: its repeated flags do not fit the points (one of -1, 0, 1 per point); not kept",
                        spec.name)
            return None
        return {"metric": spec.name, "null_points": np.asarray(null_output.points, dtype=np.int64).tolist(),
                "null": null_flags.astype(int).tolist(), "shape": shape_flags.astype(int).tolist()}
    return None


def run_null_job(job: NullJob) -> dict[str, Any]:
    """Run the methods on a null shape, store their outputs, and warm the metrics' shared quantities.

    Outputs already in the store are read, not recomputed. Returns what was done.
    """
    from shrecbench.core.geometry.context import ShapeContext
    from shrecbench.core.bench.data.dataset import Dataset
    from shrecbench.core.bench.workers.executors import limited_threads

    config = job.config
    with limited_threads(config.threads):
        registry = run_registry(config.plugins, config.store)
        store = config.open_store()
        dataset = Dataset.open(config.dataset, registry)
        null_hash = dataset.nulls[job.null].hash
        mesh = dataset.load_null(job.null)
        ctx = ShapeContext(mesh, config.disk_cache())
        outputs = _Outputs(mesh, ctx, registry, config)
        metrics = _metrics(config, registry)
        done: dict[str, Any] = {"null": job.null, "computed": [], "failed": []}
        for spec in _ordered(job.methods):
            announce(job.null, spec.label)
            key = null_key(null_hash, dict(config.setting(spec).identity))
            stored = store.load_null(job.null, spec.label, key)
            if stored is not None and not (config.retry_failed and stored[0] is None):
                output, error = stored
            else:
                try:
                    output, error = outputs.get(spec), ""
                except BaseException as exc:  # noqa: BLE001 - whatever a plugin raises fails the method
                    if is_own(exc):
                        raise
                    output, error = None, _error_text(exc)
                store.write_null(job.null, spec.label, key, output, error)
                done["computed"].append(spec.label)
            if output is None:
                done["failed"].append(spec.label)
                continue
            outputs.put(spec, output)
            for m, metric, _ in metrics:
                prepare = getattr(metric, "prepare_null", None)
                if applies(registry, m, spec.kind) and prepare is not None:
                    try:
                        prepare(ctx, output)
                    except BaseException as exc:  # noqa: BLE001 - the pairs will meet (and report) the same error
                        if is_own(exc):
                            raise
                        log.warning("preparing %s on %s failed: %s", spec.label, job.null, _error_text(exc))
        return done


def run_shape_job(job: ShapeJob) -> list[dict[str, Any]]:
    """Score each method of ``job`` on its transformed shape; store each unit's record as it finishes."""
    import time

    from shrecbench.core.geometry.context import ShapeContext
    from shrecbench.core.bench.data.dataset import Dataset
    from shrecbench.core.bench.workers.executors import limited_threads
    from shrecbench.core.plugin.protocols import ShapePair

    config = job.config
    records: list[dict[str, Any]] = []
    with limited_threads(config.threads):
        registry = run_registry(config.plugins, config.store)
        store = config.open_store()
        dataset = Dataset.open(config.dataset, registry)
        entry = next((s for s in dataset.shapes if s.id == job.shape), None)
        if entry is None:
            raise DatasetError(f"{dataset.root}: no transformed shape {job.shape!r} (did the data set change?)")
        null_hash = dataset.nulls[entry.null].hash
        metrics = _metrics(config, registry)
        load_error = ""
        try:
            null_mesh = dataset.load_null(entry.null)
            mesh = dataset.load_shape(entry)
            corr = dataset.load_correspondence(entry)
            corr.check(null_mesh.n_vertices, mesh.n_vertices)
            null_ctx = ShapeContext(null_mesh, config.disk_cache())
            ctx = ShapeContext(mesh, null_ctx.cache if config.cache_shapes else None, length_unit=null_ctx.length_unit)
            pair = ShapePair(null_ctx, ctx, corr, entry.klass, entry.strength, **pair_facts(entry, registry))
            outputs = _Outputs(mesh, ctx, registry, config)
        except BaseException as exc:  # noqa: BLE001 - a metric's prepare code may raise anything
            if is_own(exc):
                raise
            load_error = f"could not load the shape: {_error_text(exc)}"
        for spec, key in zip(job.methods, job.keys):
            announce(entry.id, spec.label)
            start = time.perf_counter()
            identity = dict(config.setting(spec).identity)
            applicable = [(m, metric, mid) for m, metric, mid in metrics if applies(registry, m, spec.kind)]
            record = unit_record(entry, spec, key, registry, identity)
            try:
                if load_error:
                    raise RuntimeError(load_error)
                null_output, error = store.read_null(entry.null, spec.label, null_key(null_hash, identity))
                if null_output is None:
                    raise RuntimeError(f"failed on the null shape {entry.null!r}: {error}")
                shape_output = outputs.get(spec)
                if null_output.points is not None:
                    record["n_points_null"] = int(len(null_output.points))
                if shape_output.points is not None:
                    record["n_points"] = int(len(shape_output.points))
                    record["points"] = shape_output.points.tolist()
                for m, metric, mid in applicable:
                    values = metric.compute(pair, null_output, shape_output)
                    record["metrics"][m.name] = {"params": mid["params"], "version": mid["version"],
                                                 "values": {k: float(v) for k, v in values.items()}}
                record["repeated"] = repeated_points(applicable, pair, null_output, shape_output)
            except BaseException as exc:  # noqa: BLE001 - SystemExit, KeyboardInterrupt: this unit's failure row
                if is_own(exc):
                    raise
                record["status"], record["error"] = "failed", _error_text(exc)
                record["metrics"] = failed_metrics(applicable, registry)
            record["seconds"] = round(time.perf_counter() - start, 4)
            record["peak_rss_mib"] = peak_rss_mib()
            store.write_unit(record)
            records.append(record)
    return records
