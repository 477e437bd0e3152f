"""Processes that end with their parent, SIGTERM handled like Ctrl-C, and run-directory locks
(docs/decisions.md D17).

* :func:`die_with_parent`: run first in every worker process (the ``process``
  backend's pool initializer, the viewer's ``preexec_fn``). On Linux it asks the
  kernel for ``SIGKILL`` when the parent dies (``PR_SET_PDEATHSIG``); everywhere
  it then checks the parent is still the one expected (it may have died before
  the request), and a watchdog thread polls ``os.getppid`` as the portable
  fallback. (Linux sends the signal when the *thread* that started the child
  ends: start worker pools from a thread that lives as long as they do, as the
  CLI's main thread does.)
* :func:`sigterm_as_interrupt`: while active, ``SIGTERM`` raises
  :class:`Terminated` (a ``KeyboardInterrupt``), so ``finally`` blocks and context
  managers run exactly as for Ctrl-C: worker pools shut down, viewers are killed,
  temporary files are removed.
* :func:`lock_directory`: an exclusive ``flock`` on a run directory itself (no
  lock file is created); a second process gets a one-line ``ValueError``.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from types import FrameType

__all__ = ["Terminated", "die_with_parent", "lock_directory", "parent_death_signal", "sigterm_as_interrupt"]

_PR_SET_PDEATHSIG = 1


class Terminated(KeyboardInterrupt):
    """Raised in the main thread on ``SIGTERM`` (see :func:`sigterm_as_interrupt`)."""


def _watch_parent(parent: int, period_s: float) -> None:
    while True:
        if os.getppid() != parent:
            os._exit(1)
        time.sleep(period_s)


def parent_death_signal() -> None:
    """Ask Linux to send this process ``SIGKILL`` when its parent thread ends
    (``PR_SET_PDEATHSIG``, kept across ``exec``); elsewhere do nothing. Safe in a
    ``preexec_fn``: no thread, no allocation beyond ctypes' own."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass  # die_with_parent's watchdog still holds


def die_with_parent(parent: int | None = None, period_s: float = 0.5) -> None:
    """Make this process die when ``parent`` (default: the current parent) dies.

    Args:
        parent: The pid of the process this one must not outlive.
        period_s: How often the watchdog thread checks ``os.getppid()``.
    """
    expected = os.getppid() if parent is None else parent
    parent_death_signal()
    if os.getppid() != expected:  # the parent died before the request
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(expected, period_s), daemon=True).start()


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated()


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While active, ``SIGTERM`` raises :class:`Terminated` in the main thread; the
    previous handler is restored on exit. Outside the main thread it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def lock_directory(directory: str | os.PathLike[str], what: str = "run directory") -> Iterator[None]:
    """Hold an exclusive lock on ``directory`` (which must exist) for the block.

    The lock is ``flock`` on the directory itself, so nothing is written, and the
    kernel drops it when the process dies however it dies.

    Raises:
        ValueError: If another process holds it (one line).
    """
    import fcntl

    d = Path(directory)
    fd = os.open(d, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ValueError(f"{what} {d} is in use by another mkalpha process") from None
        yield
    finally:
        os.close(fd)
