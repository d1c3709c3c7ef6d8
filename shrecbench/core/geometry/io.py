"""Read and write triangle meshes: OFF (fast path), OBJ, PLY, STL, each optionally gzip-compressed.

OFF is parsed here with numpy's C tokenizer (the benchmark's data is OFF, and a generic
reader is 10x slower on it). OBJ, PLY and STL go through pymeshlab, which reads and writes
them well, in a child process (:mod:`~shrecbench.core.geometry.isolated_read`) after the checks
of :mod:`~shrecbench.core.geometry.declared`, so no file can crash or exhaust the command; OFF's
declared counts are checked against its size before anything is parsed. Every failure is a :class:`MeshError` that names the file and the problem.
Writes are atomic: the file appears complete under its name or not at all.
"""

from __future__ import annotations

import contextlib
import gzip
import hashlib
import logging
import os
import tempfile
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from shrecbench.core.errors import MeshError
from shrecbench.core.geometry.mesh import Mesh
from shrecbench.core.geometry.declared import check_declared, check_off_counts
from shrecbench.core.geometry.files import atomic_write_bytes
from shrecbench.core.geometry.isolated_read import read_isolated
from shrecbench.core.geometry.validate import check_arrays, inspect_mesh

log = logging.getLogger(__name__)

FORMATS = (".off", ".obj", ".ply", ".stl")
"""Mesh formats shrecbench reads and writes; each may also end in ``.gz``."""


def mesh_format(path: str | os.PathLike[str]) -> tuple[str, bool]:
    """The format suffix (``'.off'``, ...) of ``path`` and whether it is gzip-compressed."""
    suffixes = [s.lower() for s in Path(path).suffixes]
    compressed = bool(suffixes) and suffixes[-1] == ".gz"
    if compressed:
        suffixes = suffixes[:-1]
    fmt = suffixes[-1] if suffixes else ""
    if fmt not in FORMATS:
        allowed = ", ".join(FORMATS)
        raise MeshError(
            path, f"unknown mesh format {fmt or '(no suffix)'!r}; known: {allowed} (each also .gz)"
        )
    return fmt, compressed


def is_mesh_file(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` has a suffix shrecbench reads."""
    try:
        mesh_format(path)
    except MeshError:
        return False
    return True


_PARSED: dict[tuple[bytes, str], tuple[np.ndarray, np.ndarray]] = {}
_PARSED_SIZE = 4


def read_mesh(path: str | os.PathLike[str], name: str | None = None, *, report: bool = True,
              memo: bool = False) -> Mesh:
    """Read and validate a mesh; ``name`` defaults to the file name without suffixes.

    Survivable problems (see :mod:`shrecbench.core.geometry.validate`) are logged as a warning when
    ``report`` is true. With ``memo`` the parsed arrays of the last few files read so are kept in this
    process, keyed by the SHA-256 of the file's bytes (read every time), so a file read again is not
    parsed again and a changed file never gets the old arrays; every call returns a new :class:`Mesh`
    around the same read-only arrays.
    """
    path = Path(path)
    if not path.exists():
        raise MeshError(path, "no such file")
    if not path.is_file():
        raise MeshError(path, "not a file")
    fmt, compressed = mesh_format(path)
    try:
        raw = path.read_bytes()
        if compressed:
            raw = gzip.decompress(raw)
    except (OSError, EOFError) as exc:
        raise MeshError(path, f"cannot read file ({exc.__class__.__name__}: {exc})") from None
    key = (hashlib.sha256(raw).digest(), fmt) if memo else None
    if key is not None and key in _PARSED:
        vertices, faces = _PARSED[key]
    else:
        vertices, faces = _parse(raw, fmt, path)
        if key is not None:
            parsed = Mesh(vertices, faces)  # read-only views of private bytes: nothing can change them
            vertices, faces = parsed.vertices, parsed.faces
            while len(_PARSED) >= _PARSED_SIZE:
                _PARSED.pop(next(iter(_PARSED)))
            _PARSED[key] = (vertices, faces)
    if report:
        found = inspect_mesh(vertices, faces, str(path))
        if not found.ok:
            log.warning("%s", found)
    if name is None:
        name = path.name.split(".")[0]
    return Mesh(vertices, faces, name=name, source=str(path))


def _parse(raw: bytes, fmt: str, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The checked arrays of the (decompressed) file bytes ``raw`` of format ``fmt``."""
    if fmt == ".off":
        vertices, faces = _parse_off(raw, path)
    else:
        vertices, faces = _read_with_pymeshlab(raw, fmt, path)
    return check_arrays(vertices, faces, str(path))


def _parse_off(raw: bytes, path: Path) -> tuple[np.ndarray, np.ndarray]:
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError:
        raise MeshError(path, "not an ASCII OFF file (binary OFF is not supported)") from None
    if "#" in text:
        text = "\n".join(line.split("#", 1)[0] for line in text.splitlines())
    head = text.lstrip()
    if not head.startswith(("OFF", "COFF", "NOFF", "CNOFF")):
        raise MeshError(path, "not an OFF file: it does not start with 'OFF'")
    keyword = head.split(None, 1)[0]
    rest = head[len(keyword):]
    counts = rest.split(None, 3)
    try:
        n_vertices, n_faces = int(counts[0]), int(counts[1])
    except (IndexError, ValueError):
        raise MeshError(path, "OFF header must give the vertex, face and edge counts") from None
    body = counts[3] if len(counts) > 3 else ""
    if n_vertices <= 0:
        raise MeshError(path, "empty mesh: the OFF header declares no vertices")
    if n_faces <= 0:
        raise MeshError(path, "mesh has no faces (the OFF header declares 0 faces)")
    check_off_counts(path, n_vertices, n_faces, len(body))
    newlines = np.flatnonzero(np.frombuffer(body.encode("ascii"), dtype=np.uint8) == 10)
    if newlines.size < n_vertices - 1:
        raise MeshError(path, f"OFF file ends after {newlines.size + 1} of {n_vertices} vertices")
    split = int(newlines[n_vertices - 1]) if newlines.size >= n_vertices else len(body)
    vertex_text, face_text = body[:split], body[split:]
    width = len(vertex_text[: int(newlines[0]) if newlines.size else None].split())
    if width < 3:
        raise MeshError(path, f"vertex line 1 has {width} numbers, expected at least 3")
    values = _numbers(vertex_text, path, "vertex")
    if values.size != n_vertices * width:
        raise MeshError(path, f"vertex lines do not all have {width} numbers (or hold non-numbers)")
    vertices = values.reshape(n_vertices, width)[:, :3]
    numbers = _numbers(face_text, path, "face")
    if numbers.size >= 4 * n_faces and numbers.size % 4 == 0 and np.all(numbers[0 : 4 * n_faces : 4] == 3):
        faces = numbers[: 4 * n_faces].reshape(n_faces, 4)[:, 1:]
    else:
        faces = _parse_off_faces_slowly(face_text, n_faces, path)
    if not np.all(np.mod(faces, 1) == 0):
        raise MeshError(path, "face indices are not integers")
    return vertices, faces.astype(np.int64)


def _numbers(text: str, path: Path, what: str) -> np.ndarray:
    """All whitespace-separated numbers of ``text``, parsed in C; a :class:`MeshError` naming the first non-number."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            return np.fromstring(text, sep=" ")
    except ValueError:
        pass
    for number, line in enumerate(text.splitlines(), 1):
        for token in line.split():
            try:
                float(token)
            except ValueError:
                raise MeshError(path, f"{what} block line {number}: {token!r} is not a number") from None
    raise MeshError(path, f"the {what} lines hold something that is not a number")


def _parse_off_faces_slowly(face_text: str, n_faces: int, path: Path) -> np.ndarray:
    """The general face block: find which face is not a triangle, or where the file ends."""
    rows = [line.split() for line in face_text.splitlines() if line.strip()]
    if len(rows) < n_faces:
        raise MeshError(path, f"OFF file ends after {len(rows)} of {n_faces} faces")
    for index, row in enumerate(rows[:n_faces]):
        try:
            corners = int(float(row[0]))
        except ValueError:
            raise MeshError(path, f"face {index}: {row[0]!r} is not a number") from None
        if corners != 3:
            raise MeshError(
                path, f"non-triangle face: face {index} has {row[0]} vertices (only triangles are supported)"
            )
        if len(row) < 4:
            raise MeshError(path, f"face {index} lists fewer than 3 vertex indices")
    try:
        return np.array([[float(x) for x in row[1:4]] for row in rows[:n_faces]])
    except ValueError:
        raise MeshError(path, "face lines hold non-numbers") from None


@contextlib.contextmanager
def _keep_working_directory() -> Iterator[None]:
    """Restore the working directory: MeshLab changes it to the file's folder and, when a load
    fails, leaves it there (a temporary folder that is deleted next)."""
    cwd = os.getcwd()
    try:
        yield
    finally:
        os.chdir(cwd)


def _read_with_pymeshlab(raw: bytes, fmt: str, path: Path) -> tuple[np.ndarray, np.ndarray]:
    check_declared(raw, fmt, path)
    vertices, faces, sizes = read_isolated(raw, fmt, path)
    if fmt in (".obj", ".ply") and faces.shape[0]:
        big = np.flatnonzero(sizes != 3)
        if big.size:
            first = int(big[0])
            raise MeshError(
                path,
                f"non-triangle face: face {first} has {int(sizes[first])} vertices "
                f"({big.size} such faces; only triangles are supported)",
            )
    if faces.shape[0] == 0:
        raise MeshError(path, "mesh has no faces (a point cloud is not a surface)")
    return vertices, faces


def write_mesh(mesh: Mesh, path: str | os.PathLike[str]) -> Path:
    """Write ``mesh`` atomically; the format follows the suffix. OFF output is byte-deterministic."""
    path = Path(path)
    fmt, compressed = mesh_format(path)
    if fmt == ".off":
        data = format_off(mesh)
    else:
        data = _format_with_pymeshlab(mesh, fmt)
    if compressed:
        data = gzip.compress(data, mtime=0)
    atomic_write_bytes(path, data)
    return path


def format_off(mesh: Mesh) -> bytes:
    """ASCII OFF with coordinates at full float64 precision (round-trips exactly)."""
    header = f"OFF\n{mesh.n_vertices} {mesh.n_faces} 0\n"
    vertex_text = "\n".join(map("{!r} {!r} {!r}".format, *mesh.vertices.T.tolist()))
    face_text = "\n".join(map("3 {} {} {}".format, *mesh.faces.T.tolist()))
    return (header + vertex_text + "\n" + face_text + "\n").encode("ascii")


def _format_with_pymeshlab(mesh: Mesh, fmt: str) -> bytes:
    import pymeshlab

    meshset = pymeshlab.MeshSet()
    meshset.add_mesh(pymeshlab.Mesh(vertex_matrix=mesh.vertices, face_matrix=mesh.faces.astype(np.int32)))
    with _keep_working_directory(), tempfile.TemporaryDirectory(prefix="shrecbench-") as tmp:
        local = Path(tmp) / f"mesh{fmt}"
        options = {"save_vertex_color": False, "save_face_color": False} if fmt == ".ply" else {}
        if fmt == ".obj":
            options = {"save_vertex_color": False}
        meshset.save_current_mesh(str(local), **options)
        return local.read_bytes()
