"""Writes that a kill, a full disk or a missing folder cannot leave half done: the new file is
written beside the old one and moved onto it, so a failure leaves the old file as it was."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sb3_mqf.zoo.errors import ZooError

__all__ = ["atomic_write", "temporary_path", "write_output"]


def atomic_write(path: str | Path, write: Callable[[Path], Any]) -> None:
    """Call ``write(tmp_path)`` and move the result onto ``path`` atomically.

    The temporary file lies in the same folder (``os.replace`` is atomic only
    within one file system) and keeps ``path``'s suffix, because SB3 appends
    ``.zip`` / ``.pkl`` to paths without it.
    """
    path = Path(path)
    tmp = temporary_path(path)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_output(path: str | Path, write: Callable[[Path], Any]) -> None:
    """:func:`atomic_write` for a command's ``-o`` file: a failed write leaves the old file, named in one line."""
    try:
        atomic_write(path, write)
    except OSError as exc:
        raise ZooError(
            f"-o {path}: {exc.strerror or exc}; the file is as it was (give a writable folder)"
        ) from None


def temporary_path(path: Path) -> Path:
    """The temporary file of this process for ``path`` (same folder, same suffix, a dot name)."""
    return path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
