"""File-system helpers shared by every layer: atomic writes with the umask's file mode, file-name-safe names."""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path


UNSAFE = re.compile(r"[^A-Za-z0-9_.=+-]+")
"""A run of characters that :func:`slug` replaces: anything but letters, digits and ``_.=+-``."""


def slug(text: str, max_length: int | None = None) -> str:
    """``text`` as a file-name-safe name: each run of other characters becomes one ``_``; at most
    ``max_length`` characters when given. The one rule for disk-cache entries and results files."""
    safe = UNSAFE.sub("_", text)
    return safe if max_length is None else safe[:max_length]


def current_umask() -> int:
    """The process's file-creation mask (read without changing it where the system allows)."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write to a temporary file beside ``path``, flush it to disk, then rename it into place.

    The file gets the mode a plain ``open`` would give it (``0666`` less the umask), not the
    temporary file's private ``0600``, so data sets and results can be shared. A failed write
    (a full disk, say) removes the temporary file and leaves ``path`` as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~current_umask())
        try:
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
        except OSError as exc:  # ENOSPC, EFBIG (ulimit -f), EDQUOT: the error names no file; name it
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
