"""An optional on-disk cache of expensive per-shape arrays (eigenpairs, geodesic distances).

Entries live at ``ROOT/<hash[:2]>/<mesh hash>/<key slug>.npz``, keyed by the mesh's content hash
and the quantity's parameters. Writes are atomic (temporary file, fsync, rename), so a killed
process leaves either the old entry or the new one, and concurrent writers of one entry each
leave a complete file. Every entry stores the key it was written for and a SHA-256 of its
mesh hash, key and arrays; a read that does not check out is a miss, with a warning naming the
entry (and the file is replaced). The digest catches a damaged or hand-edited entry, not one
whose writer recomputed it: whoever can write the cache can change what it holds
(docs/scaling.md, "Trust").

A cache that cannot be written (a read-only mount, another user's folder) is still read: a
failed write warns once and the cache is read-only from then on, as one built with
``writable=False`` is from the start.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import os
from pathlib import Path

import numpy as np

from shrecbench.core.geometry.files import atomic_write_bytes
from shrecbench.core.geometry.unreadable import reason

log = logging.getLogger(__name__)

FORMAT_VERSION = 2
"""2: the digest covers the mesh hash and key as well as the arrays (1: the arrays only)."""


def _digest(mesh_hash: str, slug: str, arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    h.update(json.dumps([FORMAT_VERSION, mesh_hash, slug]).encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


class DiskCache:
    """A directory of ``.npz`` entries; safe against killed processes and concurrent writers."""

    def __init__(self, root: str | os.PathLike[str], writable: bool = True):
        self.root = Path(root)
        self.writable = writable
        """``False``: entries are read, never written (set after the first write that fails)."""

    def __repr__(self) -> str:
        return f"DiskCache({str(self.root)!r})"

    def path(self, mesh_hash: str, slug: str) -> Path:
        return self.root / mesh_hash[:2] / mesh_hash / f"{slug}.npz"

    def load(self, mesh_hash: str, slug: str) -> dict[str, np.ndarray] | None:
        """The arrays stored for ``(mesh_hash, slug)``, or ``None`` if absent or not intact."""
        path = self.path(mesh_hash, slug)
        if not path.exists():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                meta = json.loads(bytes(data["__meta__"]).decode())
                if not isinstance(meta, dict):
                    raise ValueError("its metadata is not a mapping")
                arrays = {name: data[name] for name in data.files if name != "__meta__"}
        except Exception as exc:  # truncated or foreign file: a miss, not a crash
            log.warning("disk cache entry %s is unreadable (%s); recomputing", path, reason(exc))
            return None
        if meta.get("format") != FORMAT_VERSION:
            log.debug("disk cache entry %s has format %r, not %d: a miss", path, meta.get("format"), FORMAT_VERSION)
            return None
        expected = {"mesh": mesh_hash, "key": slug}
        if any(meta.get(k) != v for k, v in expected.items()) or meta.get("digest") != _digest(mesh_hash, slug, arrays):
            log.warning("disk cache entry %s (%s) does not check out (its digest of content and key differs); "
                        "recomputing", path, slug)
            return None
        return arrays

    def store(self, mesh_hash: str, slug: str, arrays: dict[str, np.ndarray]) -> Path | None:
        """Write an entry atomically; ``None`` if the cache is read-only or the write failed (one warning)."""
        if not self.writable:
            return None
        meta = {"format": FORMAT_VERSION, "mesh": mesh_hash, "key": slug, "digest": _digest(mesh_hash, slug, arrays)}
        buffer = io.BytesIO()
        payload = dict(arrays)
        payload["__meta__"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
        np.savez(buffer, **payload)
        path = self.path(mesh_hash, slug)
        try:
            atomic_write_bytes(path, buffer.getvalue())
        except OSError as exc:
            self.writable = False
            log.warning("disk cache %s cannot be written (%s: %s); it is only read from now on", self.root,
                        type(exc).__name__, exc.strerror or exc)
            return None
        return path

    def entries(self, mesh_hash: str) -> list[str]:
        """Slugs stored for one mesh."""
        folder = self.root / mesh_hash[:2] / mesh_hash
        return sorted(p.stem for p in folder.glob("*.npz")) if folder.exists() else []
