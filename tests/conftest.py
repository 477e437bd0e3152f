"""Test session settings: headless rendering by default (helpers live in ``tests/helpers/``)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")
