"""Atomic file writes: every file a run writes goes to a temporary name in the same directory,
is fsync'ed and ``os.replace``'d onto the final name, so a crash or a full disk leaves the
previous version, never a truncated one (POSIX ``rename(2)`` is atomic within a file system)."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str | Path, write: Callable, binary: bool = False) -> Path:
    """Calls ``write(fh)`` on a temporary file beside ``path`` and renames it onto ``path``; on
    any error (a full disk, an exception in ``write``) the temporary file is removed and
    ``path`` keeps its previous content."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb" if binary else "w", **({} if binary else {"newline": ""})) as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def write_text(path: str | Path, text: str) -> Path:
    return atomic_write(path, lambda fh: fh.write(text))


def write_json(path: str | Path, obj, indent: int | None = 2) -> Path:
    return write_text(path, json.dumps(obj, indent=indent))


def savez(path: str | Path, **arrays) -> Path:
    """``np.savez`` through ``atomic_write``."""
    return atomic_write(path, lambda fh: np.savez(fh, **arrays), binary=True)


def savefig(fig, path: str | Path, **kwargs) -> Path:
    """``fig.savefig`` through ``atomic_write`` (format from the suffix)."""
    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    return atomic_write(path, lambda fh: fig.savefig(fh, format=fmt, **kwargs), binary=True)
