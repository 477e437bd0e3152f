"""No silent stretch (mkalpha_mj.util.progress, the CLI's long work, make's set-up): piped meters
count their own unit at the rate of the work since the phase began, a run's bar starts
before its first population is scored, `view --web` says where it serves, and the
Makefile's set-up shows pip's output."""

from __future__ import annotations

import io
import os
import re
import select
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mkalpha_mj import cli
from mkalpha_mj.util import progress
from mkalpha_mj.util.progress import ProgressPrinter, meter

ROOT = Path(__file__).resolve().parents[2]


class _Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_piped_meter_rates_count_only_the_work_since_the_phase_began(monkeypatch: pytest.MonkeyPatch) -> None:
    """The first line of a phase that starts at 60/1000 has no rate (on main it printed
    89418784.27it/s: 60 evaluations over microseconds); 10 s later at 260 the rate is 20.0
    evaluations/s and 37 s are left; the unit is the counted word."""
    clock = _Clock()
    monkeypatch.setattr(progress.time, "monotonic", clock)
    out = io.StringIO()
    printer = ProgressPrinter(stream=out, interval_s=5.0, tty=False)
    printer("evolve gp: 60/1000 evaluations, best 3.00")
    clock.now += 10.0
    printer("evolve gp: 260/1000 evaluations, best 4.00")
    clock.now += 1.0
    printer("evolve gp: 280/1000 evaluations, best 4.00")  # within 5 s: no line
    lines = out.getvalue().splitlines()
    assert lines == [
        "evolve gp: 60/1000 evaluations, best 3.00 "
        "[  6% 60/1000 evaluations, 00:00 elapsed, ? evaluations/s]",
        "evolve gp: 260/1000 evaluations, best 4.00 [ 26% 260/1000 evaluations, 00:10 elapsed, "
        "20.0 evaluations/s, 00:37 left]",
    ]
    assert "it/s" not in out.getvalue()


def test_units_are_the_counted_things() -> None:
    """`minute 3/60` counts minutes, `40/200 cells` cells; a rate is the done count over time."""
    assert meter(3, 60, 0, 60.0, "minutes") == "  5% 3/60 minutes, 01:00 elapsed, 0.05 minutes/s, 19:00 left"
    out = io.StringIO()
    printer = ProgressPrinter(stream=out, tty=False)
    printer("online: minute 0/60, collisions 0")
    printer("screen: 40/200 cells")
    text = out.getvalue()
    assert "0/60 minutes" in text and "40/200 cells" in text


def test_terminal_bar_counts_from_its_first_update() -> None:
    """A tty bar that starts at 60 of 1000 (a resumed run) shows evaluations/s over what it
    did since: 40 evaluations in about 0.2 s is at most a few hundred a second, never the
    60 it started with divided by microseconds."""
    out = io.StringIO()
    with ProgressPrinter(stream=out, tty=True) as printer:
        printer("evolve gp: 60/1000 evaluations")
        time.sleep(0.2)
        printer("evolve gp: 100/1000 evaluations")
    text = out.getvalue()
    rates = [float(r) for r in re.findall(r"([0-9.]+) evaluations/s", text)]
    assert rates and max(rates) < 300, text


def test_evolve_shows_its_bar_before_the_first_population_is_scored(tmp_path: Path) -> None:
    """The first progress line of a fresh run is 0/N, sent before any evaluation (on main the
    first came once the whole first population was scored: half of a smoke run's time)."""
    from mkalpha_mj.evolve.controllers.config import EvolutionConfig
    from mkalpha_mj.evolve.controllers.run import run_evolution

    lines: list[str] = []
    config = EvolutionConfig.preset("gp", "smoke", evaluations=60)
    run_evolution(config, 0, tmp_path / "run", backend="serial", progress=lines.append)
    assert lines[0] == "evolve gp: 0/60 evaluations, scoring the first population"
    assert lines[-1].startswith("evolve gp: 60/60 evaluations")


def test_online_rate_line_names_the_minutes_it_averages(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`online --minutes 1` says "last 1 min", the mean over the one minute there is (on main
    "last 10 min"); its progress starts at minute 0."""
    assert cli.main(["online", "--minutes", "1", "--arena", "box", "-o", str(tmp_path / "o")]) == 0
    captured = capsys.readouterr()
    import pandas as pd

    per_minute = pd.read_csv(tmp_path / "o" / "collisions_per_minute.csv")["collisions"]
    assert f"last 1 min {per_minute.mean():.2f}/min" in captured.out
    assert "last 10 min" not in captured.out
    assert captured.err.splitlines()[0].startswith("online: minute 0/1")


def test_the_makefile_set_up_shows_pip_output() -> None:
    """make test and make demo install with pip's own output (on main `pip -q`: two minutes
    of silence); pip's progress bars show on a terminal."""
    text = (ROOT / "Makefile").read_text()
    installs = [line for line in text.splitlines() if "pip install" in line]
    assert len(installs) >= 2
    for line in installs:
        assert not re.search(r"\s(-q|--quiet)\b", line), line


def _port_free(port: int) -> bool:
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def test_view_web_prints_the_url_it_serves(tmp_path: Path) -> None:
    """`mkalpha view FILE.rrd --web` prints one line with the web viewer's 127.0.0.1 address
    (on main it printed nothing) and keeps serving until stopped."""
    import rerun as rr

    from mkalpha_mj.recording.viewer import VIEWER_PORTS

    if not all(_port_free(p) for p in VIEWER_PORTS):
        pytest.skip(f"the viewer's ports {VIEWER_PORTS} are in use on this machine")
    path = tmp_path / "t.rrd"
    stream = rr.RecordingStream("t", recording_id="t")
    stream.save(path)
    stream.log("p", rr.Points3D([[0.0, 0.0, 0.0]]))
    stream.flush()
    stream.disconnect()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "mkalpha_mj.cli", "view", str(path), "--web"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    )
    try:
        ready, _, _ = select.select([proc.stdout], [], [], 60.0)
        assert ready, "no line within 60 s"
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert line.startswith(f"serving t.rrd at http://127.0.0.1:{VIEWER_PORTS[1]}/?url="), line
        assert "127.0.0.1%3A9876" in line
        assert proc.poll() is None  # still serving
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)
