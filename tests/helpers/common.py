"""Shared test helpers.

Tests that need a system package (avr-gcc, simavr, software Vulkan) call
:func:`require`; it skips with the reason outside CI and fails in CI
(``MKALPHA_CI=1``, set by ``.ci/run``), where the Makefile installs them.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import sys
from pathlib import Path
from types import ModuleType

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


def require(condition: bool, reason: str) -> None:
    """Skip (locally) or fail (in CI) when a system requirement is missing."""
    if condition:
        return
    if os.environ.get("MKALPHA_CI") == "1":
        pytest.fail(f"CI requires it: {reason}")
    pytest.skip(reason)


def require_tool(name: str) -> str:
    """The path of a command-line tool, or skip/fail naming the missing one."""
    path = shutil.which(name)
    require(path is not None, f"{name} is not installed (make test installs it as root with apt)")
    assert path is not None
    return path


STUDIES = Path(__file__).resolve().parents[2] / "studies"


def load_study(name: str) -> ModuleType:
    """Import ``studies/<name>.py`` as its own module ``study_<name>``, so a test can call its ``main``."""
    spec = importlib.util.spec_from_file_location(f"study_{name}", STUDIES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module
