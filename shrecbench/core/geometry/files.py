"""File-system helpers shared by every layer: atomic writes with the umask's file mode, file-name-safe names,
the one rule confining a stored relative path to its root, a probe of whether a folder can be written."""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path, PurePosixPath

from shrecbench.core.errors import UnsafePathError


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


def inside(root: str | os.PathLike[str], relative: object, what: str) -> Path:
    """``root / relative``, refused unless it stays inside ``root``: the one rule for every path read
    from a data set's manifest or from a cache.

    ``relative`` must be a non-empty relative path without ``..`` (or ``\\``), and where it exists it
    must not resolve (through symlinks) outside ``root``. Anything else is an
    :class:`~shrecbench.core.errors.UnsafePathError` whose one line names ``what`` (the entry) and why.
    Nothing is read or written.
    """
    def refuse(reason: str) -> UnsafePathError:
        return UnsafePathError(f"{what}: {relative!r} {reason}; refusing to read or write it")

    if not isinstance(relative, str) or not relative.strip():
        raise refuse("is not a relative file path")
    if "\x00" in relative or "\\" in relative:
        raise refuse("holds a NUL or backslash")
    pure = PurePosixPath(relative)
    if pure.is_absolute() or os.path.isabs(relative):
        raise refuse(f"is an absolute path (it must be relative to {root})")
    if ".." in pure.parts:
        raise refuse(f"goes up with '..' (it must stay inside {root})")
    base = Path(root)
    path = base / relative
    real_root = os.path.realpath(base)
    real = os.path.realpath(path)
    if os.path.commonpath([real_root, real]) != real_root:
        raise refuse(f"resolves through a symlink to {real}, outside {root}")
    return path


def writable_dir(path: str | os.PathLike[str]) -> tuple[bool, str]:
    """Whether a file can be created in the folder ``path`` (made if missing), and if not, why.

    Tries it (a permission check alone is wrong on a read-only mount or for root)."""
    try:
        Path(path).mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".probe.", suffix=".part", dir=path)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        return False, f"{type(exc).__name__}: {exc.strerror or exc}"
    return True, ""
