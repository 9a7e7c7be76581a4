"""SIGINT and SIGTERM during training: checkpoint, then exit 128 + the signal number; never in the middle of a save.

:func:`checkpoint_on_signals` turns the signals into :class:`Interrupted` (whatever disposition the process
inherited: started in the background from a non-interactive shell, SIGINT arrives ignored). Inside
:func:`signals_deferred` (a checkpoint or the best model being written) a signal is held and raised when the write
is complete, so an interrupt never leaves a half-written zip or turns into torch's writer error.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM during training: checkpoint, then exit with 128 + the signal number."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_deferred = {"depth": 0, "pending": None}


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM while the body runs (a file being written); raise the held one once it is done."""
    _deferred["depth"] += 1
    try:
        yield
    finally:
        _deferred["depth"] -= 1
    if _deferred["depth"] == 0 and _deferred["pending"] is not None:
        signum, _deferred["pending"] = _deferred["pending"], None
        raise Interrupted(signum)


@contextlib.contextmanager
def checkpoint_on_signals() -> Iterator[None]:
    """Turn SIGINT and SIGTERM (what schedulers and Ray send) into :class:`Interrupted` while the body runs."""
    if threading.current_thread() is not threading.main_thread():  # signal handlers live in the main thread only
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        if _deferred["depth"]:
            _deferred["pending"] = signum
            return
        raise Interrupted(signum)

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
        _deferred["pending"] = None
