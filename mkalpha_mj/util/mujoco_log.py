"""MuJoCo's warnings as one line per process, nothing written to the working directory.

MuJoCo's default warning handler prints every warning and appends it to ``MUJOCO_LOG.TXT``
in the working directory: an unstable setting could print hundreds of lines and leave a file
outside the run's ``-o`` (docs/hardening.md, "Outputs"). :func:`install` replaces it (through
``mujoco.set_mju_user_warning``) with one that writes the first warning of the process to
stderr as one line and counts the rest (:func:`warnings_seen`).
"""

from __future__ import annotations

import sys

import mujoco

from mkalpha_mj.util.safe_io import one_line

__all__ = ["install", "warnings_seen"]

_state = {"installed": False, "count": 0}


def _on_warning(message: str) -> None:
    _state["count"] += 1
    if _state["count"] == 1:
        text = one_line(str(message), total_limit=200)
        sys.stderr.write(f"mkalpha: MuJoCo warning: {text} (further MuJoCo warnings are not shown)\n")
        sys.stderr.flush()


def install() -> None:
    """Route this process's MuJoCo warnings to :func:`_on_warning` (once; idempotent)."""
    if not _state["installed"]:
        mujoco.set_mju_user_warning(_on_warning)
        _state["installed"] = True


def warnings_seen() -> int:
    """MuJoCo warnings this process has had since :func:`install`."""
    return _state["count"]
