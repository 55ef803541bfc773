"""Atomic file writes. Everything the project keeps on disk (label banks, policy exports, portable run
states, tracked seeds, evaluation chunk timings) goes through :func:`write_atomic`: the bytes go to a
temporary file in the target's folder, are flushed to disk, and the file is renamed over the target
(then the folder is synced), so a reader never sees half a file and a killed write leaves the old one.
A folder written whole (a shipped policy, a run collected into the repository) goes through
:func:`write_folder`: staged in a temporary folder beside it and renamed into place."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import BinaryIO


def write_atomic(path: Path | str, write: Callable[[BinaryIO], object]) -> Path:
    """Call ``write(fh)`` on a binary temporary file beside ``path``, then rename it to ``path``."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)
    return path


def write_folder(dest: Path | str, files: Mapping[str, Path | bytes]) -> Path:
    """``dest`` holding exactly ``files`` (relative path -> a file to copy or the bytes to write), replacing
    what it held: staged in a temporary folder beside it and renamed into place, so a failure leaves
    ``dest`` as it was and no staging folder behind."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", dir=dest.parent))
    try:
        for inner, source in files.items():
            target = staging / inner
            target.parent.mkdir(parents=True, exist_ok=True)
            if isinstance(source, bytes):
                target.write_bytes(source)
            else:
                shutil.copyfile(source, target)
        old = dest.with_name(f".{dest.name}.replaced")
        if dest.exists():
            dest.rename(old)
        staging.rename(dest)
        shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return dest
