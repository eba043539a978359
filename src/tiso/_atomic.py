"""Atomic file writes, and the output folder they go into.

The lowest layer of tiso's file writing: robot files (:mod:`tiso.files`),
results (:mod:`tiso.io`), figures, reports and MJCF all write through here,
so that an interrupted run never leaves a half-written file. It imports
nothing of tiso but its exceptions, so any module may use it.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from .exceptions import ModelError

__all__ = ["check_output_folder", "write_atomic", "write_atomic_with"]


def write_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Write `text` to `path` atomically; returns the path."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; use the usual mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_atomic_with(
    path: str | os.PathLike[str], write: Callable[[str], None]
) -> Path:
    """Call ``write(tmp)`` for a temporary file beside `path`, then rename it to `path`.

    For writers that need a file name (numpy, matplotlib, Pillow). The
    temporary name keeps the suffix, the file gets the usual permissions, and
    on any failure the temporary file is removed and `path` is left as it was.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix
    )
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_output_folder(out_dir: str | os.PathLike[str]) -> Path:
    """Make `out_dir` (and parents) and check it is a writable folder.

    Raises
    ------
    ModelError
        With a one-line reason, before any work is done.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ModelError(f"output folder {str(out)!r} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ModelError(
            f"cannot create output folder {str(out)!r}: {err.strerror or err}"
        ) from None
    if not os.access(out, os.W_OK):
        raise ModelError(f"output folder {str(out)!r} is not writable")
    return out
