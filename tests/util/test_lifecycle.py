"""The reaper's view of what a token owns (mkalpha_mj.util.lifecycle; docs/hardening.md "Ray")."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mkalpha_mj.util import lifecycle

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")

# A parent that carries the token starts a child with an empty environment (as a process that
# renames itself loses what /proc shows of it), prints the child's pid, then waits.
PARENT = (
    "import subprocess, sys, time\n"
    "child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'], env={})\n"
    "print(child.pid, flush=True)\n"
    "time.sleep(60)\n"
)


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def test_owned_are_the_token_carriers_their_descendants_and_the_known() -> None:
    token = lifecycle.owner_token()
    env = {**os.environ, lifecycle.OWNER_ENV: token}
    parent = subprocess.Popen([sys.executable, "-c", PARENT], env=env, stdout=subprocess.PIPE, text=True)
    assert parent.stdout is not None
    child = int(parent.stdout.readline())
    try:
        owned = lifecycle.owned_processes(token)
        assert set(owned) == {parent.pid, child}  # the child lacks the token: found as a descendant
        assert lifecycle.owned_processes(lifecycle.owner_token()) == {}  # another token owns nothing
        parent.kill()
        parent.wait()
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and Path(f"/proc/{child}/stat").read_text().split()[3] == str(
            parent.pid
        ):
            time.sleep(0.05)
        assert lifecycle.owned_processes(token) == {}  # orphaned: neither carrier nor descendant
        assert set(lifecycle.owned_processes(token, owned)) == {child}  # but known, same start time
        assert lifecycle.owned_processes(token, {child: "0"}) == {}  # a reused pid is never taken
        assert lifecycle.kill_owned(token, owned) == 1
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and _alive(child):
            time.sleep(0.05)
        assert not _alive(child)
    finally:
        for pid in (parent.pid, child):
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
        parent.wait()
