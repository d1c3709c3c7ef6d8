"""The on-disk layout of a benchmark data set, and its manifest.

::

    DATA_DIR/
      manifest.json                      what is here (written last, atomically)
      null/<null>.off                    the null shapes
      shapes/<null>/<class>.<strength>.off
      shapes/<null>/<class>.<strength>.corr.npz   ground truth: to_null, from_null (int64, -1 = none)

``manifest.json`` holds ``{"format": 1, "seed": S, "generator": {...}, "nulls": [...],
"shapes": [...]}``; each shape entry names its null shape, class, strength, files, the
transformation's parameters and version, its own seed and what the transformation reported
(``info``). Files are written atomically and a shape enters the manifest only after both of
its files are complete, so an interrupted generation never leaves a shape that looks complete.
The manifest has no timestamps: the same seed gives byte-identical files.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from shrecbench.core.errors import DatasetError, MeshError, UnsafePathError
from shrecbench.core.geometry.files import atomic_write_bytes, inside
from shrecbench.core.geometry.io import read_mesh, write_mesh
from shrecbench.core.geometry.jsonsafe import jsonable
from shrecbench.core.geometry.mesh import Mesh
from shrecbench.core.plugin.protocols import Correspondence

if TYPE_CHECKING:
    from shrecbench.core.plugin.protocols import TransformedShape
    from shrecbench.core.plugin.registry import Registry

FORMAT_VERSION = 1
MANIFEST = "manifest.json"

STRENGTHS = (1, 2, 3, 4, 5)
"""The strengths of every transformation class (the benchmark's columns)."""


def shape_seed(seed: int, null: str, klass: str, strength: int) -> int:
    """The seed of one transformed shape: stable across runs, platforms and generation order."""
    text = f"{seed}/{null}/{klass}/{strength}".encode()
    return int.from_bytes(hashlib.sha256(text).digest()[:8], "little")


@dataclass(frozen=True)
class NullEntry:
    name: str
    file: str
    n_vertices: int
    n_faces: int
    hash: str
    source: str = ""
    repair: dict[str, int] = field(default_factory=dict)
    """What generation removed to make the null shape edge-manifold (empty: nothing)."""


@dataclass(frozen=True)
class ShapeEntry:
    """One transformed shape of the data set."""

    id: str
    null: str
    klass: str
    strength: int
    file: str
    correspondence: str
    seed: int
    plugin: dict[str, str] = field(default_factory=dict)
    params: dict[str, Any] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)
    n_vertices: int = 0
    hash: str = ""

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["class"] = data.pop("klass")
        return data

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> "ShapeEntry":
        data = dict(data)
        data["klass"] = data.pop("class")
        return cls(**data)


class Dataset:
    """A data set directory: null shapes, transformed shapes, ground truth."""

    def __init__(self, root: str | os.PathLike[str], manifest: dict[str, Any], registry: "Registry | None" = None):
        self.root = Path(root)
        self.manifest = manifest
        self.registry = registry
        """The transformation classes a damaged shape is rebuilt with (:meth:`regenerate`); ``None``: not rebuilt."""
        self.nulls = {n["name"]: NullEntry(**n) for n in manifest.get("nulls", [])}
        self.shapes = [ShapeEntry.from_json(s) for s in manifest.get("shapes", [])]

    @classmethod
    def open(cls, root: str | os.PathLike[str], registry: "Registry | None" = None) -> "Dataset":
        """The data set at ``root``; with ``registry`` a damaged transformed shape is rebuilt on reading."""
        root = Path(root)
        path = root / MANIFEST
        if not root.is_dir():
            raise DatasetError(f"{root}: no such data set directory")
        if not path.exists():
            raise DatasetError(f"{root}: not a data set (no {MANIFEST}); generate one with 'shrecbench dataset generate'")
        try:
            manifest = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise DatasetError(f"{path}: unreadable manifest ({exc})") from None
        if manifest.get("format") != FORMAT_VERSION:
            raise DatasetError(f"{path}: manifest format {manifest.get('format')!r}, expected {FORMAT_VERSION}")
        try:
            check_manifest_paths(root, manifest, str(path))
            return cls(root, manifest, registry)
        except UnsafePathError as exc:
            raise DatasetError(str(exc)) from None
        except (TypeError, KeyError, AttributeError) as exc:
            raise DatasetError(f"{path}: malformed manifest ({type(exc).__name__}: {exc})") from None

    @property
    def seed(self) -> int | None:
        return self.manifest.get("seed")

    def null_path(self, null: str) -> Path:
        return inside(self.root, self.nulls[null].file, f"{self.root / MANIFEST}: null shape {null!r} file")

    def shape_path(self, entry: ShapeEntry) -> Path:
        return inside(self.root, entry.file, f"{self.root / MANIFEST}: shape {entry.id!r} file")

    def correspondence_path(self, entry: ShapeEntry) -> Path:
        """Where the ground truth of ``entry`` is (inside the data set, else an error)."""
        return inside(self.root, entry.correspondence, f"{self.root / MANIFEST}: shape {entry.id!r} correspondence")

    def load_null(self, null: str) -> Mesh:
        """The null shape, checked against the manifest's hash (a mismatch is a :class:`DatasetError`)."""
        if null not in self.nulls:
            raise DatasetError(f"{self.root}: no null shape {null!r}; have {', '.join(self.nulls)}")
        entry = self.nulls[null]
        path = self.null_path(null)
        mesh, problem = _verified_read(path, null, entry.hash, memo=True)  # read by every job of its shapes
        if mesh is not None:
            return mesh
        source = f" from {entry.source}" if entry.source else ""
        raise DatasetError(f"{path}: {problem}; a null shape cannot be rebuilt from the data set: run "
                           f"'shrecbench dataset generate' again{source} into {self.root}")

    def load_shape(self, entry: ShapeEntry) -> Mesh:
        """A transformed shape, checked against the manifest's hash; a damaged one is regenerated (with a warning)."""
        mesh, problem = _verified_read(self.shape_path(entry), entry.id, entry.hash)
        return mesh if mesh is not None else self.regenerate(entry, problem).mesh

    def load_correspondence(self, entry: ShapeEntry) -> Correspondence:
        path = self.correspondence_path(entry)
        try:
            with np.load(path, allow_pickle=False) as data:
                corr = Correspondence(data["to_null"], data["from_null"])
            if entry.n_vertices and corr.to_null.shape[0] != entry.n_vertices:
                raise ValueError(f"{corr.to_null.shape[0]} rows for {entry.n_vertices} vertices")
            return corr
        except Exception as exc:  # noqa: BLE001 - truncated, foreign or inconsistent: rebuild it
            problem = f"unreadable correspondence ({type(exc).__name__}: {exc})"
        return self.regenerate(entry, problem).correspondence

    def regenerate(self, entry: ShapeEntry, problem: str) -> "TransformedShape":
        """Rebuild a damaged shape from its null shape, class, strength, seed and parameters, and rewrite its files.

        The rebuilt mesh must have the manifest's hash (else a :class:`DatasetError` says to
        regenerate the data set: e.g. the class used other poses, or its version changed).
        """
        import logging

        from shrecbench.core.geometry.context import ShapeContext

        log = logging.getLogger(__name__)
        path = self.shape_path(entry)
        hint = f"{path}: {problem}; run 'shrecbench dataset generate' again into {self.root} to rebuild it"
        if isinstance(entry.info, dict) and entry.info.get("imported"):
            raise DatasetError(f"{path}: {problem}; an imported shape cannot be rebuilt from the data set: run "
                               f"'shrecbench dataset import' again into {self.root}")
        if self.registry is None:
            raise DatasetError(hint)
        try:
            null = self.load_null(entry.null)
            name = entry.plugin.get("name", entry.klass) if isinstance(entry.plugin, dict) else entry.klass
            transformation = self.registry.create("transformation", name, dict(entry.params))
            result = transformation.apply(null, entry.strength, np.random.default_rng(entry.seed), ShapeContext(null), ())
        except Exception as exc:  # noqa: BLE001 - cannot rebuild here: say how to
            raise DatasetError(f"{hint} (rebuilding it here failed: {type(exc).__name__}: {exc})") from None
        mesh = Mesh(result.mesh.vertices, result.mesh.faces, name=entry.id)
        if entry.hash and mesh.content_hash != entry.hash:
            raise DatasetError(f"{hint} (rebuilt here it differs from the original: other poses or another version)")
        corr_path = self.correspondence_path(entry)
        write_mesh(mesh, path)
        atomic_write_bytes(corr_path, _npz_bytes(to_null=result.correspondence.to_null,
                                                                        from_null=result.correspondence.from_null))
        log.warning("%s: %s; regenerated it (same hash as the manifest's)", path, problem)
        from shrecbench.core.plugin.protocols import TransformedShape

        return TransformedShape(mesh, result.correspondence, dict(result.info))

    def select(
        self,
        classes: list[str] | tuple[str, ...] | None = None,
        strengths: list[int] | tuple[int, ...] | None = None,
        nulls: list[str] | tuple[str, ...] | None = None,
    ) -> list[ShapeEntry]:
        return [
            s for s in self.shapes
            if (classes is None or s.klass in classes)
            and (strengths is None or s.strength in strengths)
            and (nulls is None or s.null in nulls)
        ]


class DatasetWriter:
    """Writes a data set shape by shape; the manifest is rewritten atomically after each shape."""

    def __init__(self, root: str | os.PathLike[str], seed: int, generator: dict[str, Any],
                 class_order: Sequence[str] = ()):
        self.root = Path(root)
        self.class_order = {c: i for i, c in enumerate(class_order)}
        """Where each class's shapes sort in the manifest (its registered order); others after, by name."""
        self.root.mkdir(parents=True, exist_ok=True)
        self.manifest: dict[str, Any] = {"format": FORMAT_VERSION, "seed": int(seed), "generator": generator,
                                         "nulls": [], "shapes": []}
        existing = self.root / MANIFEST
        if existing.exists():
            try:
                old = json.loads(existing.read_text())
            except json.JSONDecodeError:
                old = {}
            if old.get("format") == FORMAT_VERSION and old.get("seed") == int(seed):
                try:
                    check_manifest_paths(self.root, old, str(existing))
                except UnsafePathError as exc:
                    raise DatasetError(str(exc)) from None
                self.manifest["nulls"] = old.get("nulls", [])
                self.manifest["shapes"] = old.get("shapes", [])

    def shape_entry(self, shape_id: str) -> ShapeEntry | None:
        """The manifest entry of ``shape_id``, if it has one."""
        for s in self.manifest["shapes"]:
            if s["id"] == shape_id:
                return ShapeEntry.from_json(s)
        return None

    def null_entry(self, name: str) -> NullEntry | None:
        """The manifest entry of the null shape ``name``, if it has one."""
        for n in self.manifest["nulls"]:
            if n["name"] == name:
                return NullEntry(**n)
        return None

    def drop_shapes(self, null: str) -> None:
        """Forget every shape of ``null`` (its null shape changed); files are overwritten when regenerated."""
        self.manifest["shapes"] = [s for s in self.manifest["shapes"] if s["null"] != null]
        self._write_manifest()

    def record_shape(self, entry: ShapeEntry) -> None:
        """Add a shape whose files :func:`write_shape_files` has written (in this or another process)."""
        self.manifest["shapes"] = [s for s in self.manifest["shapes"] if s["id"] != entry.id] + [entry.to_json()]
        self._write_manifest()

    def set_complete(self, complete: bool) -> None:
        """Mark whether the last generation produced every shape it was asked for."""
        self.manifest["complete"] = bool(complete)
        self._write_manifest()

    def add_null(self, mesh: Mesh, source: str = "", repair: dict[str, int] | None = None) -> NullEntry:
        rel = f"null/{mesh.name}.off"
        write_mesh(mesh, inside(self.root, rel, f"null shape {mesh.name!r}"))
        entry = NullEntry(mesh.name, rel, mesh.n_vertices, mesh.n_faces, mesh.content_hash, source, dict(repair or {}))
        self.manifest["nulls"] = [n for n in self.manifest["nulls"] if n["name"] != mesh.name] + [asdict(entry)]
        self._write_manifest()
        return entry

    def add_shape(
        self,
        null: str,
        klass: str,
        strength: int,
        mesh: Mesh,
        correspondence: Correspondence,
        seed: int,
        plugin: dict[str, str],
        params: dict[str, Any],
        info: dict[str, Any],
    ) -> ShapeEntry:
        entry = write_shape_files(self.root, null, klass, strength, mesh, correspondence, seed, plugin, params, info)
        self.record_shape(entry)
        return entry

    def _write_manifest(self) -> None:
        self.manifest["nulls"].sort(key=lambda n: n["name"])
        order = self.class_order
        self.manifest["shapes"].sort(key=lambda s: (s["null"], order.get(s["class"], len(order)), s["class"],
                                                    s["strength"]))
        text = json.dumps(self.manifest, indent=1, sort_keys=True) + "\n"
        atomic_write_bytes(self.root / MANIFEST, text.encode())


def write_shape_files(
    root: str | os.PathLike[str],
    null: str,
    klass: str,
    strength: int,
    mesh: Mesh,
    correspondence: Correspondence,
    seed: int,
    plugin: dict[str, str],
    params: dict[str, Any],
    info: dict[str, Any],
) -> ShapeEntry:
    """Write one shape's mesh and ground truth atomically under ``root``; return its manifest entry.

    Touches no manifest, so worker processes can call it; the writer then records the entry.
    """
    root = Path(root)
    shape_id = f"{null}.{klass}.{strength}"
    rel = f"shapes/{null}/{klass}.{strength}.off"
    rel_corr = f"shapes/{null}/{klass}.{strength}.corr.npz"
    write_mesh(mesh, inside(root, rel, f"shape {shape_id!r}"))
    atomic_write_bytes(inside(root, rel_corr, f"shape {shape_id!r}"), _npz_bytes(to_null=correspondence.to_null, from_null=correspondence.from_null))
    return ShapeEntry(shape_id, null, klass, strength, rel, rel_corr, int(seed), dict(plugin), jsonable(params),
                      jsonable(info), mesh.n_vertices, mesh.content_hash)


def check_manifest_paths(root: str | os.PathLike[str], manifest: dict[str, Any], where: str) -> None:
    """Refuse a manifest with any file path that leads outside ``root`` (an :class:`UnsafePathError`
    naming the entry); nothing is read or written."""
    for null in manifest.get("nulls", []):
        inside(root, null.get("file"), f"{where}: null shape {null.get('name')!r} file")
    for shape in manifest.get("shapes", []):
        for field_name in ("file", "correspondence"):
            inside(root, shape.get(field_name), f"{where}: shape {shape.get('id')!r} {field_name}")


def file_matches(path: str | os.PathLike[str], content_hash: str) -> bool:
    """Whether the mesh file at ``path`` reads and has ``content_hash`` (no hash recorded: it only has to read)."""
    try:
        mesh = read_mesh(path, report=False)
    except (MeshError, OSError):
        return False
    return not content_hash or mesh.content_hash == content_hash


def _npz_bytes(**arrays: np.ndarray) -> bytes:
    """An uncompressed .npz with a fixed member timestamp, so equal arrays give equal bytes."""
    import io
    import zipfile

    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_STORED) as archive:
        for name, array in arrays.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, np.ascontiguousarray(array), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            archive.writestr(info, member.getvalue())
    return buffer.getvalue()


def _verified_read(path: Path, name: str, expected_hash: str | None, memo: bool = False) -> tuple[Mesh | None, str]:
    """``(mesh, "")`` when ``path`` reads and matches ``expected_hash`` (if any), else ``(None, problem)``;
    ``memo``: see :func:`~shrecbench.core.geometry.io.read_mesh`."""
    try:
        mesh = read_mesh(path, name=name, report=False, memo=memo)
    except MeshError as exc:
        return None, exc.problem
    if not expected_hash or mesh.content_hash == expected_hash:
        return mesh, ""
    return None, "its content differs from the manifest's hash (the file was altered)"
