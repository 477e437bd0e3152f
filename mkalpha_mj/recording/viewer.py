"""The rerun viewer process: live streaming, ``rerun rrd verify`` and ``mkalpha view``."""

from __future__ import annotations

import importlib.util
import os
import re
import signal
import socket
import subprocess
import sys
import urllib.parse
from pathlib import Path

from mkalpha_mj.recording import _env

__all__ = ["DEFAULT_LIVE_URL", "VIEWER_PORTS", "live_url", "verify_rrd", "view", "viewer_binary"]

DEFAULT_LIVE_URL = "rerun+http://127.0.0.1:9876/proxy"


def live_url(connect: str | None = None, spawn: bool = False) -> str | None:
    """The gRPC url a recording streams to while its file is written, or None.

    Args:
        connect: A running viewer's url (``rerun+http://HOST:PORT/proxy``) or just its port;
            the viewer started with ``rerun`` listens on :data:`DEFAULT_LIVE_URL`.
        spawn: Start a viewer bound to 127.0.0.1 on a free port (it stays open after the
            command ends) and return its url.

    Raises:
        ValueError: Both given, a malformed url, or no display for a spawned viewer.
    """
    if connect is not None and spawn:
        raise ValueError("give --connect or --spawn, not both")
    if connect is not None:
        text = connect.strip()
        if text.isdigit():
            return f"rerun+http://127.0.0.1:{int(text)}/proxy"
        if not re.fullmatch(r"rerun(\+https?)?://[^/\s]+(/proxy)?", text):
            raise ValueError(f"--connect wants rerun+http://HOST:PORT/proxy or a port, got {connect!r}")
        return text if text.endswith("/proxy") else text + "/proxy"
    if not spawn:
        return None
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise ValueError(
            "no display for a spawned rerun viewer (DISPLAY and WAYLAND_DISPLAY are unset); use --connect"
        )
    exe = viewer_binary()
    quiet_analytics(exe)
    port = free_port()
    subprocess.Popen(
        [str(exe), "--bind", "127.0.0.1", "--port", str(port)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=cli_env(),
        start_new_session=True,  # the viewer outlives the command
    )
    return f"rerun+http://127.0.0.1:{port}/proxy"


def viewer_binary() -> Path:
    """The rerun viewer/CLI binary itself (not the ``rerun`` wrapper script, whose child
    survives a kill)."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is None or spec.origin is None:
        raise OSError("the rerun_cli package of rerun-sdk is missing (reinstall rerun-sdk)")
    exe = Path(spec.origin).with_name("rerun.exe" if sys.platform == "win32" else "rerun")
    if not exe.is_file():
        raise OSError(f"the rerun binary is missing at {exe} (reinstall rerun-sdk)")
    return exe


ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


def cli_env() -> dict[str, str]:
    env = dict(os.environ)
    env["RUST_LOG"] = _env.USER_RUST_LOG or "error"  # the CLI's own reports, not the SDK's "off"
    env["NO_COLOR"] = "1"
    return env


def quiet_analytics(exe: Path) -> None:
    """Run ``rerun analytics disable`` once if the user never configured analytics: the CLI
    otherwise prints a welcome banner on its first run (``make setup`` does the same)."""
    if os.name != "posix":
        return
    base = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    if (base / "rerun" / "analytics.json").exists():
        return
    subprocess.run([str(exe), "analytics", "disable"], capture_output=True, timeout=30, check=False)


def verify_rrd(path: str | Path, timeout_s: float = 120.0) -> Path:
    """Check an ``.rrd`` file with ``rerun rrd verify`` (footers included) before using it.

    Raises:
        ValueError: If the file is missing, not a file, or not a valid, complete recording;
            the message is one line.
    """
    p = Path(path)
    if not p.exists():
        raise ValueError(f"{p}: no such file")
    if not p.is_file():
        raise ValueError(f"{p}: not a file")
    with p.open("rb") as fh:
        magic = fh.read(4)
    if magic != b"RRF2":
        raise ValueError(f"{p}: not a rerun .rrd file (no RRF2 header)")
    exe = viewer_binary()
    quiet_analytics(exe)
    try:
        res = subprocess.run(
            [str(exe), "rrd", "verify", str(p)],
            capture_output=True,
            text=True,
            timeout=timeout_s,
            env=cli_env(),
            check=False,
        )
    except subprocess.TimeoutExpired:
        raise ValueError(f"{p}: rerun rrd verify did not finish in {timeout_s:g} s") from None
    out = ANSI.sub("", res.stdout + "\n" + res.stderr)
    if res.returncode != 0 or "1 file verified without error" not in out:
        lines = [ln.strip() for ln in out.splitlines() if ln.strip()]
        errors = [ln for ln in lines if "rror" in ln or "issing" in ln] or lines or ["unknown"]
        reason = errors[0].removeprefix("Error: ")
        raise ValueError(f"{p}: not a valid rerun recording: {reason}")
    return p


def view(path: str | Path, *, web: bool = False) -> int:
    """Open a recording in the rerun viewer (blocks until it is closed); servers bind 127.0.0.1.

    Args:
        path: The ``.rrd`` file; it is verified first.
        web: Serve the web viewer on 127.0.0.1 instead of opening a native window.

    Returns:
        The viewer's exit status.

    Raises:
        ValueError: On a missing or corrupt file, or no display for the native viewer.
    """
    p = verify_rrd(path)
    exe = viewer_binary()
    cmd = [str(exe), "--bind", "127.0.0.1"]
    if web:
        cmd += ["--web-viewer"]
    elif sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise ValueError(
            "no display for the rerun viewer (DISPLAY and WAYLAND_DISPLAY are unset); "
            "use --web, or `mkalpha record ... --screenshot FILE.png`"
        )
    for port in VIEWER_PORTS if web else VIEWER_PORTS[:1]:
        _check_port_free(port)
    from mkalpha_mj.util.lifecycle import parent_death_signal

    # its own process group, killed on any exit of ours (Ctrl-C, SIGTERM via the CLI);
    # and it dies with us if we are killed outright
    proc = subprocess.Popen([*cmd, str(p)], start_new_session=True, preexec_fn=parent_death_signal)
    if web:  # the viewer itself logs nothing at our log level: say where it is
        print(f"serving {p.name} at {web_viewer_url()} (Ctrl-C stops it)", flush=True)
    try:
        return proc.wait()
    finally:
        if proc.poll() is None:
            kill_group(proc)


VIEWER_PORTS = (9876, 9090)
"""The viewer's gRPC port and (``--web``) its web viewer's port, on 127.0.0.1."""


def web_viewer_url() -> str:
    """The address ``view --web`` serves: the web viewer, told where the recording's server is."""
    grpc, web = VIEWER_PORTS
    server = urllib.parse.quote(f"rerun+http://127.0.0.1:{grpc}/proxy", safe="")
    return f"http://127.0.0.1:{web}/?url={server}"


def _check_port_free(port: int) -> None:
    """Refuse a port something already listens on (one line), before starting the viewer."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # TIME_WAIT is not "in use"
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            raise ValueError(
                f"port {port} on 127.0.0.1 is in use (another rerun viewer?); stop it and retry"
            ) from None


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def kill_group(proc: subprocess.Popen[bytes]) -> None:
    """Stop a process group started with ``start_new_session``: SIGTERM, then SIGKILL."""
    for sig, wait in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue
