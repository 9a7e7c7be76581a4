"""One process per run directory: an advisory lock (``flock``) on ``DIR/.lock`` held while a run or a sweep works in it.

The kernel drops the lock when the holder exits, however it exits (a ``kill -9`` included), so a lock file left
behind by a dead process never blocks a later run; a directory in use is refused with one line naming the holder.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from agents.errors import InputError

LOCK_NAME = ".lock"


class RunDirInUse(InputError):
    """Another live process works in this run (or sweep) directory."""


@contextlib.contextmanager
def locked(path: str | Path, flag: str = "--run-dir") -> Iterator[Path]:
    """Hold ``path``'s lock for the ``with`` block (creating the directory); :class:`RunDirInUse` if it is held."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd = os.open(path / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise InputError(f"{flag}: cannot write to {path} ({exc.strerror or exc})") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
        os.close(fd)
        raise RunDirInUse(
            f"{flag}: {path} is in use by another process (pid {holder}); wait for it to finish or choose another directory"
        ) from None
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
