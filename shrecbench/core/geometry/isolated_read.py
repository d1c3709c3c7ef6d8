"""OBJ, PLY and STL read by pymeshlab in a child process, so a file that crashes the reader fails alone.

pymeshlab is native code: a crafted file can make it segfault or allocate without bound, which in
the main process ends the command. Here the reader runs in ``python -I`` (no current folder, no
``PYTHONPATH``: it imports only numpy and pymeshlab) on a private copy of the bytes and hands back
the arrays in an ``.npz``; a crash is a :class:`MeshError` naming the file and the signal. The cost is
one interpreter start with the pymeshlab import, paid only for these formats, never for OFF
(a 642-vertex PLY: 0.024 s in process, 0.57 s isolated, measured on a busy 2-core machine).
"""

from __future__ import annotations

import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from shrecbench.core.errors import MeshError

CHILD = r"""
import os, sys
import numpy as np
import pymeshlab

src, out = sys.argv[1], sys.argv[2]
os.chdir(os.path.dirname(src))
meshset = pymeshlab.MeshSet()
try:
    meshset.load_new_mesh(src)
except Exception as exc:
    open(out + ".error", "w").write(" ".join(str(exc).split()))
    sys.exit(0)
mesh = meshset.current_mesh()
vertices = mesh.vertex_matrix().astype(np.float64)
faces = mesh.face_matrix().astype(np.int64)
sizes = np.array([len(p) for p in mesh.polygonal_face_list()] if faces.shape[0] else [], dtype=np.int64)
np.savez(out, vertices=vertices, faces=faces, sizes=sizes)
"""
"""The child's program: load ``argv[1]``, write ``argv[2]`` (arrays) or ``argv[2].error`` (pymeshlab's message)."""

TIMEOUT = 600.0
"""Seconds the reader may take on one file."""


def read_isolated(raw: bytes, fmt: str, path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(vertices, faces, polygon sizes)`` of the mesh bytes ``raw`` in format ``fmt``, read in a child.

    Every failure (pymeshlab's error, a crash, a timeout) is a :class:`MeshError` naming ``path``.
    """
    with tempfile.TemporaryDirectory(prefix="shrecbench-read-") as tmp:
        src, out = Path(tmp) / f"mesh{fmt}", Path(tmp) / "out.npz"
        src.write_bytes(raw)
        try:
            done = subprocess.run(
                [sys.executable, "-I", "-c", CHILD, str(src), str(out)],
                capture_output=True,
                text=True,
                timeout=TIMEOUT,
                stdin=subprocess.DEVNULL,
            )
        except subprocess.TimeoutExpired:
            raise MeshError(path, f"reader took more than {TIMEOUT:.0f} s; stopped") from None
        except OSError as exc:
            raise MeshError(path, f"cannot start the reader ({type(exc).__name__}: {exc})") from None
        error = out.with_name(out.name + ".error")
        if error.exists():
            raise MeshError(path, f"cannot parse as {fmt[1:].upper()} ({error.read_text()})")
        if done.returncode < 0:
            raise MeshError(path, f"reader crashed (signal {-done.returncode}, {_signal_name(-done.returncode)})")
        if done.returncode != 0 or not out.exists():
            last = (done.stderr.strip().splitlines() or [""])[-1]
            raise MeshError(path, f"reader failed (exit {done.returncode}{': ' + last if last else ''})")
        with np.load(out, allow_pickle=False) as data:
            return data["vertices"], data["faces"], data["sizes"]


def _signal_name(number: int) -> str:
    try:
        return signal.Signals(number).name
    except ValueError:
        return "unknown signal"
