"""The ``ray`` backend's boundary with Ray itself (docs/hardening.md "Ray").

* :func:`start_local`: a local Ray that listens on 127.0.0.1 only and leaves no process
  behind. ``ray.init(_node_ip_address="127.0.0.1")`` alone does not do it: Ray turns a
  loopback node address into the machine's outward one unless its single-machine mode is on
  (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``, read by ``ray._private.services``), and its
  servers bind every interface unless the node address is 127.0.0.1. Its gcs_server and
  raylet die with this process (Ray's own ``PR_SET_PDEATHSIG``), but the raylet's agents
  (``ray::DashboardAgent``, ``ray::RuntimeEnvAgent``) wait about a minute on the dead GCS
  before they exit: every process of the local Ray carries a token in its environment, and
  :func:`mkalpha_mj.util.lifecycle.start_reaper` kills them once this process is gone.
* :func:`route_messages`: Ray prints the errors it receives (``(raylet) A worker died...``)
  on *stdout*; they go to stderr instead, a lost worker as one line of ours.
* :func:`lost` names a Ray failure (raylet or workers lost) in one line.
"""

from __future__ import annotations

import logging
import os
import sys
import threading
from typing import Any

__all__ = ["LOOPBACK", "lost", "route_messages", "start_local", "worker_deaths"]

LOOPBACK = "127.0.0.1"
_SINGLE_MACHINE_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
_reaper: Any = None  # the watchdog of the local Rays started by this process (kept open)
_token = ""  # what the processes of those Rays carry in their environment
_lock = threading.Lock()
_deaths = 0


def worker_deaths() -> int:
    """Ray workers this process was told died (their tasks are retried by Ray)."""
    return _deaths


def start_local(workers: int) -> None:
    """Start a local Ray of ``workers`` CPUs on 127.0.0.1, watched by a reaper.

    Raises:
        ValueError: If Ray would not use the loopback address (a Ray version that ignores
            the settings above); the Ray started is stopped first.
    """
    global _reaper, _token
    import ray

    from mkalpha_mj.util import lifecycle

    if _reaper is None or _reaper.poll() is not None:  # started before Ray, so a kill mid-init is covered
        _token = lifecycle.owner_token()
        _reaper = lifecycle.start_reaper(_token)
    overrides = {lifecycle.OWNER_ENV: _token, _SINGLE_MACHINE_ENV: "0"}
    saved_env = {k: os.environ.get(k) for k in overrides}
    constants: Any = getattr(getattr(ray, "_private", None), "ray_constants", None)
    saved_flag = getattr(constants, "ENABLE_RAY_CLUSTER", None)
    os.environ.update(overrides)  # the processes ray.init starts inherit them
    if saved_flag is not None:
        constants.ENABLE_RAY_CLUSTER = False  # read at import time: this process may have imported ray
    try:
        ray.init(
            num_cpus=workers,
            include_dashboard=False,
            log_to_driver=False,
            logging_level=logging.WARNING,
            _node_ip_address=LOOPBACK,
        )
    finally:
        if saved_flag is not None:
            constants.ENABLE_RAY_CLUSTER = saved_flag
        for key, value in saved_env.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    address = ray.util.get_node_ip_address()
    if address != LOOPBACK:
        ray.shutdown()
        raise ValueError(f"this Ray ({ray.__version__}) would listen on {address}, not only on {LOOPBACK}")


def _note_worker_death() -> None:
    global _deaths
    with _lock:
        _deaths += 1
        first = _deaths == 1
    if first:
        print("mkalpha: a Ray worker died; Ray retries its tasks (results unchanged)", file=sys.stderr)


def route_messages() -> None:
    """Send what Ray's driver prints to stderr, never stdout; Ray's own messages about its
    workers and raylet (``pid == "raylet"``) become one line on the first lost worker."""
    worker: Any = getattr(getattr(__import__("ray"), "_private", None), "worker", None)
    original = getattr(worker, "print_to_stdstream", None)
    if original is None or getattr(original, "_mkalpha_routed", False):
        return

    def to_stderr(data: dict[str, Any], ignore_prefix: bool) -> None:
        if data.get("pid") == "raylet":
            text = "\n".join(str(line) for line in data.get("lines", []))
            if "worker died" in text.lower():
                _note_worker_death()
            return
        original({**data, "is_err": True}, ignore_prefix)

    to_stderr._mkalpha_routed = True  # type: ignore[attr-defined]
    worker.print_to_stdstream = to_stderr


def lost(exc: BaseException) -> str:
    """One line for a Ray failure that is not the task's own error."""
    first = (str(exc).strip().splitlines() or [""])[0]
    return f"the Ray workers were lost ({type(exc).__name__}: {first})"
