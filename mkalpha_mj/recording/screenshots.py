"""PNG screenshots of a recording from the headless rerun viewer (``mkalpha record --screenshot``)."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mkalpha_mj.recording.streams import check_output
from mkalpha_mj.recording.viewer import (
    ANSI,
    cli_env,
    free_port,
    kill_group,
    quiet_analytics,
    verify_rrd,
    viewer_binary,
)
from mkalpha_mj.util.safe_io import atomic_path

__all__ = ["ScreenshotResult", "screenshot"]

_SCREEN_SIZE = (1280, 800)
_TOAST_S = 2.5


@dataclass(frozen=True)
class ScreenshotResult:
    """What :func:`screenshot` produced.

    Attributes:
        path: The PNG written.
        seconds: Wall time from starting the viewer to the saved file.
        view_errors: ``"view name: summary"`` for each error a view reported.
        view_warnings: The same for warnings.
        timeline: The timeline the cursor was put on.
        time: Where the cursor was put (the last step).
    """

    path: Path
    seconds: float
    view_errors: tuple[str, ...]
    view_warnings: tuple[str, ...]
    timeline: str
    time: int


@contextmanager
def _headless_viewer(port: int, log_path: Path, size: tuple[int, int]) -> Iterator[subprocess.Popen[bytes]]:
    """Start the viewer binary headless on 127.0.0.1:port in its own process group;
    kill the group on exit."""
    exe = viewer_binary()
    quiet_analytics(exe)
    env = cli_env()
    env["RERUN_APP_ONLY"] = "true"
    with log_path.open("wb") as log:
        proc = subprocess.Popen(
            [
                str(exe),
                "--headless",
                "--bind",
                "127.0.0.1",
                "--port",
                str(port),
                "--hide-welcome-screen",
                "--window-size",
                f"{size[0]}x{size[1]}",
                "--memory-limit",
                "1GiB",
            ],
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,
        )
    try:
        yield proc
    finally:
        kill_group(proc)


def _viewer_reason(log_path: Path) -> str:
    """The telling line of the viewer's log: a panic or an error, else its last line."""
    try:
        text = ANSI.sub("", log_path.read_text(errors="replace"))
    except OSError:
        return ""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    for ln in lines:
        if "panicked at" in ln:
            hint = " (no usable Vulkan driver? Debian: apt install mesa-vulkan-drivers)"
            return ln + (hint if "render" in ln or "adapter" in ln else "")
    errors = [ln for ln in lines if "ERROR" in ln or ln.startswith("Error")]
    return (errors or lines or [""])[-1]


class _ViewerDiedError(OSError):
    """The headless viewer process exited early."""


def _until(deadline: float, what: str, log_path: Path, fn: Any) -> Any:
    """Call ``fn`` until it returns a truthy value; raise (with the viewer's last log line)."""
    last_error: Exception | None = None
    while time.monotonic() < deadline:
        try:
            value = fn()
        except _ViewerDiedError:
            raise
        except Exception as exc:  # the viewer is not answering yet
            last_error = exc
            value = None
        if value:
            return value
        time.sleep(0.2)
    why = _viewer_reason(log_path) or (str(last_error).splitlines()[0] if last_error else "")
    suffix = f": {why}" if why else ""
    raise OSError(f"headless rerun viewer: timed out waiting for {what}{suffix}")


def screenshot(
    rrd: str | Path,
    png: str | Path,
    *,
    timeline: str = "step",
    timeout_s: float = 90.0,
    size: tuple[int, int] = _SCREEN_SIZE,
) -> ScreenshotResult:
    """A PNG of a recording at its last time, without a display (the headless viewer).

    Starts the viewer binary itself headless on 127.0.0.1 at a free port (own process
    group), connects :class:`rerun.experimental.ViewerClient`, opens the file, waits
    until it has loaded with the whole ``timeline``, puts the time cursor at its end,
    saves a screenshot and kills the process group. Needs a Vulkan driver (Debian's
    ``mesa-vulkan-drivers`` gives a software one).

    Raises:
        ValueError: If the recording is missing or corrupt, or lacks ``timeline``.
        OSError: If the viewer does not start, load or shoot within ``timeout_s``.
    """
    from rerun.experimental import ViewerClient

    src = verify_rrd(rrd).resolve()
    # absolute, but not resolved: a symlink at the output is replaced, never followed
    # (docs/hardening.md, "Outputs")
    out = Path(os.path.abspath(check_output(png, ".png")))
    start = time.monotonic()
    deadline = start + timeout_s
    with tempfile.TemporaryDirectory(prefix="mkalpha-shot-") as tmp:
        log_path = Path(tmp) / "viewer.log"
        shot = Path(tmp) / "shot.png"
        port = free_port()
        with _headless_viewer(port, log_path, size) as proc:

            def answering() -> Any:
                if proc.poll() is not None:
                    raise_dead()
                viewer = ViewerClient(f"rerun+http://127.0.0.1:{port}/proxy")
                viewer.get_state()
                return viewer

            def raise_dead() -> None:
                msg = _viewer_reason(log_path) or f"exit status {proc.returncode}"
                raise _ViewerDiedError(f"headless rerun viewer exited: {msg}")

            client = _until(deadline, "the viewer to start", log_path, answering)
            answered = time.monotonic()
            client.open(str(src))

            def loaded() -> Any:
                if proc.poll() is not None:
                    raise_dead()
                state = client.get_state()
                if state.loading or not state.recordings:
                    return None
                for recording in state.recordings:
                    for tl in recording.timelines:
                        if tl.name == timeline and tl.end is not None:
                            return recording, tl
                return None

            recording, tl = _until(deadline, f"{src.name} to load", log_path, loaded)
            client.set_time(timeline, sequence=int(tl.end), play_state="paused", recording=recording.store_id)

            def at_end() -> Any:
                state = client.get_state()
                rec = next(r for r in state.recordings if r.store_id == recording.store_id)
                return state if rec.current_time == tl.end and state.views else None

            state = _until(deadline, "the time cursor", log_path, at_end)
            # the viewer's start-up toast ("Listening for gRPC connections") hides part of
            # the screen for about 1.5 s after it answers
            time.sleep(max(0.0, answered + _TOAST_S - time.monotonic()))
            client.save_screenshot(str(shot))
            _until(deadline, "the screenshot file", log_path, shot.is_file)
            state = client.get_state()
        reports = [(v.name or v.view_class, r) for v in state.views for r in v.reports]
        with atomic_path(out) as tmp_png:
            shutil.copyfile(shot, tmp_png)
    elapsed = time.monotonic() - start
    return ScreenshotResult(
        path=out,
        seconds=elapsed,
        view_errors=tuple(f"{n}: {r.summary}" for n, r in reports if r.severity == "error"),
        view_warnings=tuple(f"{n}: {r.summary}" for n, r in reports if r.severity != "error"),
        timeline=timeline,
        time=int(tl.end),
    )
