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
* :func:`start_reaper`: for processes this one does not start itself (a local Ray's
  agents and workers, started by its raylet), a watchdog process that, once this one has
  died however it died, kills (``SIGKILL``) every process whose environment carries
  ``OWNER_ENV=<token>`` (docs/hardening.md "Ray").
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import secrets
import select
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from types import FrameType

__all__ = [
    "OWNER_ENV",
    "Terminated",
    "WorkersDiedError",
    "die_with_parent",
    "kill_owned",
    "lock_directory",
    "owner_token",
    "parent_death_signal",
    "sigterm_as_interrupt",
    "start_reaper",
]

_PR_SET_PDEATHSIG = 1


class Terminated(KeyboardInterrupt):
    """Raised in the main thread on ``SIGTERM`` (see :func:`sigterm_as_interrupt`)."""


class WorkersDiedError(RuntimeError):
    """Evaluation workers died and cannot be replaced: a process pool broken too many times
    in a row doing nothing, or a Ray whose raylet or workers are lost beyond its retries
    (``mkalpha_mj.evaluate.evaluator``). The CLI reports it in one line, exit 1.

    ``exit_at_once`` is set when this process cannot end normally: a local Ray whose raylet
    died leaves Ray's C++ core worker in a state whose teardown at interpreter exit crashes
    (SIGSEGV after our line), so the CLI flushes its streams and ends with ``os._exit``.
    """

    def __init__(self, message: str, *, exit_at_once: bool = False) -> None:
        super().__init__(message)
        self.exit_at_once = exit_at_once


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


# ----------------------------------------------------------------------- reaper
OWNER_ENV = "MKALPHA_OWNER"
"""The environment variable that marks the processes a reaper kills (see :func:`start_reaper`)."""

REAPER_PERIOD_S = 0.1
REAPER_PATIENCE_S = 5.0
"""How long the reaper keeps sweeping after the owner's death (a dying raylet may still fork)."""
REAPER_WATCH_S = 0.5
"""How often the reaper notes the owned processes while their owner lives (their
descendants, whose parents may die first, are then still known at the owner's death)."""


def owner_token() -> str:
    """A token no other process holds: this process's id and 64 random bits."""
    return f"{os.getpid()}-{secrets.token_hex(8)}"


def _processes() -> dict[int, tuple[int, str, bytes]]:
    """``pid -> (parent pid, start time, initial environment)`` of every process ``/proc``
    lets this user read, this process left out."""
    found: dict[int, tuple[int, str, bytes]] = {}
    for entry in Path("/proc").iterdir() if Path("/proc").is_dir() else ():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            stat = (entry / "stat").read_text()
            environ = (entry / "environ").read_bytes()
        except OSError:
            continue
        fields = stat[stat.rfind(")") + 2 :].split()  # after "pid (comm) ": state, ppid, ...
        found[int(entry.name)] = (int(fields[1]), fields[19], environ)
    return found


def owned_processes(token: str, known: dict[int, str] | None = None) -> dict[int, str]:
    """``pid -> start time`` of the processes this token owns: those whose *initial*
    environment holds ``OWNER_ENV=token``, their descendants (a process that renames itself,
    as Ray's agents do, overwrites the environment ``/proc`` shows), and the processes of
    ``known`` still alive with the same start time (so a reused pid is never taken)."""
    needle = f"{OWNER_ENV}={token}".encode()
    procs = _processes()
    owned = {pid: st for pid, (_, st, env) in procs.items() if needle in env.split(b"\0")}
    owned.update({pid: st for pid, st in (known or {}).items() if pid in procs and procs[pid][1] == st})
    grown = True
    while grown:
        children = {pid: st for pid, (ppid, st, _) in procs.items() if ppid in owned and pid not in owned}
        owned.update(children)
        grown = bool(children)
    return owned


def kill_owned(token: str, known: dict[int, str] | None = None) -> int:
    """``SIGKILL`` every process :func:`owned_processes` names (processes of other users
    cannot be read and are left alone); return how many were signalled."""
    killed = 0
    for pid in owned_processes(token, known):
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
            killed += 1
    return killed


def start_reaper(token: str) -> subprocess.Popen[bytes]:
    """Start a watchdog that outlives this process by at most a few seconds and kills what
    this process leaves behind: every process whose environment carries ``OWNER_ENV=token``
    (give that variable to the processes to watch when they are started) and their
    descendants, which it notes every :data:`REAPER_WATCH_S` while this process lives.

    The watchdog reads its stdin, a pipe whose only writer is this process: end of file
    means this process is gone, however it ended (``SIGKILL`` included), and the watchdog
    sweeps for :data:`REAPER_PATIENCE_S` at most, then exits. It runs in its own session,
    so Ctrl-C on the terminal reaches the CLI, which cleans up first. Keep the returned
    handle for as long as the watched processes may run: its pipe closes with it.
    """
    env = {k: v for k, v in os.environ.items() if k != OWNER_ENV}
    return subprocess.Popen(
        [sys.executable, "-m", "mkalpha_mj.util.lifecycle", token],
        stdin=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,
    )


def _reap(token: str) -> None:
    known: dict[int, str] = {}  # what the token owned while the owner lived (kept by start time)
    with contextlib.suppress(OSError):
        while True:  # nothing is written; end of file means the owner is gone
            ready, _, _ = select.select([sys.stdin.buffer], [], [], REAPER_WATCH_S)
            if ready and not os.read(sys.stdin.fileno(), 4096):
                break
            known = owned_processes(token, known)
    deadline = time.monotonic() + REAPER_PATIENCE_S
    quiet = 0  # sweeps in a row that found nothing
    while quiet < 3 and time.monotonic() < deadline:
        quiet = quiet + 1 if kill_owned(token, known) == 0 else 0
        time.sleep(REAPER_PERIOD_S)


if __name__ == "__main__":
    _reap(sys.argv[1])
