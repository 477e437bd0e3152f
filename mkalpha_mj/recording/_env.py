"""Silence rerun's own log lines before rerun is first imported (``recording/__init__`` imports this first).

rerun's log lines (a full disk gives three) would break the one-line error contract; its
failures surface as exceptions, turned into one line by the writers. ``RUST_LOG=warn``
shows them again; the viewer process gets the user's own setting (:data:`USER_RUST_LOG`).
"""

from __future__ import annotations

import os

USER_RUST_LOG = os.environ.get("RUST_LOG")
"""The user's ``RUST_LOG`` before this package set it."""
os.environ.setdefault("RUST_LOG", "off")
