"""Checks of what a mesh file declares against what it holds, made before any reader allocates.

A header can declare 10^8 vertices in 177 bytes, and a face can name vertex 10^13 of three; a
reader that trusts them allocates gigabytes or writes out of bounds. Each check here reads only the
header (or the face lines), in Python, and raises a :class:`MeshError` naming the file and the
problem when the file cannot hold what it declares.
"""

from __future__ import annotations

import re
import struct
from pathlib import Path

from shrecbench.core.errors import MeshError

PLY_SIZES = {
    "char": 1,
    "int8": 1,
    "uchar": 1,
    "uint8": 1,
    "short": 2,
    "int16": 2,
    "ushort": 2,
    "uint16": 2,
    "int": 4,
    "int32": 4,
    "uint": 4,
    "uint32": 4,
    "float": 4,
    "float32": 4,
    "double": 8,
    "float64": 8,
}
"""Bytes of each PLY scalar type."""

MAX_HEADER = 1 << 16
"""Longest PLY header read (bytes)."""


def check_off_counts(path: Path, n_vertices: int, n_faces: int, body_bytes: int) -> None:
    """An ASCII OFF body of ``body_bytes`` holds at least 6 bytes per vertex (``0 0 0``) and, apart, 8 per
    face (``3 0 1 2``): a header declaring more is refused before anything is parsed (a file that is
    merely short gets the parser's own message, which says where it ends)."""
    if 6 * n_vertices - 1 > body_bytes or 8 * n_faces - 1 > body_bytes:
        raise MeshError(
            path,
            f"the OFF header declares {n_vertices} vertices and {n_faces} faces, more than "
            f"its {body_bytes} bytes of data can hold",
        )


def check_ply(raw: bytes, path: Path) -> None:
    """The elements a PLY header declares fit in the bytes after it (each value at least 1 byte and a
    separator in ASCII, its type's size in binary; a list at least its count)."""
    end = raw.find(b"end_header", 0, MAX_HEADER)
    if not raw.startswith(b"ply") or end < 0:
        raise MeshError(path, "cannot parse as PLY (no 'ply' ... 'end_header' header)")
    newline = raw.find(b"\n", end)
    data_bytes = len(raw) - (newline + 1 if newline >= 0 else len(raw))
    ascii_format = False
    least = 0
    element: tuple[str, int] | None = None
    counts: list[tuple[str, int]] = []
    per_item = 0
    for number, line in enumerate(raw[:end].decode("ascii", "replace").splitlines(), 1):
        words = line.split()
        if not words:
            continue
        if words[0] == "format" and len(words) > 1:
            ascii_format = words[1] == "ascii"
        elif words[0] == "element":
            least += element[1] * per_item if element else 0
            try:
                count = int(words[2])
            except (IndexError, ValueError):
                raise MeshError(path, f"PLY header line {number}: malformed element line {line.strip()!r}") from None
            if count < 0:
                raise MeshError(path, f"PLY header line {number}: negative element count {count}")
            element, per_item = (words[1], count), 0
            counts.append(element)
        elif words[0] == "property" and element is not None:
            if ascii_format:
                per_item += 2
            elif len(words) > 2 and words[1] == "list":
                per_item += PLY_SIZES.get(words[2], 1)
            else:
                per_item += PLY_SIZES.get(words[1] if len(words) > 1 else "", 1)
    least += element[1] * per_item if element else 0
    if ascii_format:
        least -= 1  # the last value needs no separator
    if least > data_bytes:
        declared = ", ".join(f"{n} {w}" for w, n in counts)
        raise MeshError(path, f"the PLY header declares {declared}, more than its {data_bytes} bytes of data can hold")


def check_stl(raw: bytes, path: Path) -> None:
    """A binary STL (one not starting with ``solid``, or whose size fits its count) holds 50 bytes per
    triangle it declares."""
    if len(raw) >= 84:
        count = struct.unpack_from("<I", raw, 80)[0]
        if len(raw) == 84 + 50 * count:
            return
    if raw.lstrip()[:5].lower() == b"solid":
        return  # ASCII STL: the reader allocates as it reads
    if len(raw) < 84:
        raise MeshError(path, f"binary STL of {len(raw)} bytes is shorter than its 84-byte header")
    count = struct.unpack_from("<I", raw, 80)[0]
    if 84 + 50 * count > len(raw):
        raise MeshError(
            path,
            f"the binary STL declares {count} triangles, more than its {len(raw)} bytes can hold "
            f"({(len(raw) - 84) // 50})",
        )


def check_obj(raw: bytes, path: Path) -> None:
    """Every face index of an OBJ file names one of its vertices (1..n, or -n..-1 counted back)."""
    text = raw.decode("utf-8", "replace")
    n_vertices = len(re.findall(r"(?m)^[ \t]*v[ \t]", text))
    for number, line in enumerate(text.splitlines(), 1):
        words = line.split()
        if not words or words[0] not in ("f", "l", "p"):
            continue
        for word in words[1:]:
            head = word.split("/", 1)[0]
            try:
                index = int(head)
            except ValueError:
                raise MeshError(path, f"OBJ line {number}: face index {head!r} is not an integer") from None
            if index == 0 or abs(index) > n_vertices:
                raise MeshError(
                    path, f"OBJ line {number}: face index {index} is out of range (the file has {n_vertices} vertices)"
                )


def check_declared(raw: bytes, fmt: str, path: Path) -> None:
    """The check of ``fmt`` (``.obj``, ``.ply``, ``.stl``), before the third-party reader sees ``raw``."""
    {".obj": check_obj, ".ply": check_ply, ".stl": check_stl}[fmt](raw, path)
