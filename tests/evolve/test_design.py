"""``mkalpha design`` (docs/ceiling-and-design.md): kill-resume identity, one-line errors,
the outputs, and the exported header against the Python table."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers.common import require_tool

from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.evolve.design.config import DesignConfig

CLI = [sys.executable, "-m", "mkalpha_mj.cli", "-q", "design"]
SMOKE_1 = ["--budget", "smoke", "--sensors", "1", "--seed", "3", "--backend", "serial"]
"""15 one-sensor layouts: three rounds, two finalists, in seconds."""
CANDIDATES = "111100000000000,101000010000010,100100100100000,110000000000011,100010001000100"


def _wait_for_jobs(journal: Path, proc: subprocess.Popen[bytes], at_least: int) -> int:
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError("the run finished before it could be killed")
        try:
            lines = journal.read_text().count("\n")
        except OSError:
            lines = 0
        if lines >= at_least:
            return lines
        time.sleep(0.02)
    raise AssertionError("no journal appeared")


def test_sigkill_then_resume_ends_like_an_uninterrupted_run(tmp_path: Path) -> None:
    """A design run killed with SIGKILL mid-way and resumed with --resume writes the same
    bytes (every file but timing.json, the journal included) as an uninterrupted one."""
    full = tmp_path / "full"
    subprocess.run([*CLI, *SMOKE_1, "--out", str(full)], check=True, capture_output=True)
    cut = tmp_path / "cut"
    proc = subprocess.Popen(
        [*CLI, *SMOKE_1, "--out", str(cut)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    done = _wait_for_jobs(cut / "journal.jsonl", proc, 6)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    total = (full / "journal.jsonl").read_text().count("\n")
    assert done < total
    assert not (cut / "summary.md").exists()
    resumed = subprocess.run(
        [*CLI, "--resume", str(cut), "--backend", "serial"], capture_output=True, text=True
    )
    assert resumed.returncode == 0, resumed.stderr
    names = sorted(p.name for p in full.iterdir() if p.name != "timing.json")
    assert names == sorted(p.name for p in cut.iterdir() if p.name != "timing.json")
    for name in names:
        assert (cut / name).read_bytes() == (full / name).read_bytes(), name


def test_outputs_and_the_header_match_the_table_on_every_percept(tmp_path: Path) -> None:
    """A 4-sensor design over a shortlist writes every output; the controller names the robot
    and scene it was designed for; the exported C, compiled on the host, gives the Python
    table's command for all 16 percepts; the MJCF scene compiles."""
    import mujoco

    from mkalpha_mj.export.host import load_host_controller

    require_tool("gcc")
    out = tmp_path / "d"
    args = ["--budget", "smoke", "--backend", "serial", "--set", f"candidates={CANDIDATES}"]
    done = subprocess.run([*CLI, *args, "--out", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    for name in ("layout.json", "best_controller.json", "scene.xml", "mkalpha_controller.h", "ranking.png"):
        assert (out / name).stat().st_size > 0, name
    summary = (out / "summary.md").read_text()
    assert "Mirror-image pairs" in summary and "| round 0 | 5 | 3 |" in summary
    ctl = load_controller(out / "best_controller.json")
    layout = json.loads((out / "layout.json").read_text())
    assert ctl.layout.spec == layout["genome"] and layout["genome"] in CANDIDATES.split(",")
    assert ctl.provenance["robot"]["diameter_m"] == 0.1
    assert ctl.provenance["scene"]["layout"] == ctl.layout.spec
    decide = load_host_controller(out / "mkalpha_controller.h")
    assert len(ctl.table) == 16
    assert [decide(p) for p in range(16)] == list(ctl.table)
    mujoco.MjModel.from_xml_path(str(out / "scene.xml"))
    assert done.stdout.splitlines()[0].startswith(f"best layout {ctl.layout.spec}")


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--budget", "smoke", "--sensors", "0"], "--sensors must be at least 1"),
        (["--budget", "smoke", "--sensors", "9"], "9 sensors"),
        (["--budget", "smoke", "--minutes", "0.001"], "is too short for 1365 layouts"),
        (["--budget", "smoke", "--minutes", "soon"], "--minutes must be a number"),
        (["--budget", "smoke", "--set", "halving.final=0"], "final must be an integer of at least 1"),
        (["--budget", "smoke", "--set", "candidates=1"], "genome '1' has 1 genes"),
        (["--budget", "smoke", "--set", "robot.nonsense=1"], "nonsense"),
        (["--budget", "smoke", "--start", "/nonexistent.json"], "nonexistent"),
        (["--resume", "/nonexistent/run"], "config.json is missing"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(tmp_path: Path, args: list[str], match: str) -> None:
    out = tmp_path / "never"
    extra = [] if "--resume" in args else ["--out", str(out)]
    done = subprocess.run([*CLI, *args, *extra], capture_output=True, text=True)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and match in lines[0], done.stderr
    assert not out.exists()


def test_minutes_set_the_evaluations_from_the_recorded_rate() -> None:
    """--minutes scales the evaluations to the largest multiple whose plan fits minutes at the
    fixed rate: the same minutes give the same sizes, twice the minutes about twice the plan."""
    base = DesignConfig.preset("smoke", sensors=2)
    one = base.sized_for_minutes(2.0)
    assert one == base.sized_for_minutes(2.0)
    k = one.halving.evaluations // base.halving.evaluations
    assert k >= 1 and one.halving.final_evaluations == k * base.halving.final_evaluations
    assert one.planned_seconds() <= 2.0 * 60 < one.planned_seconds() * 2
    assert one.planned_jobs() == base.planned_jobs()
    bigger = DesignConfig.preset("smoke", sensors=2).sized_for_minutes(4.0)
    assert bigger.halving.evaluations >= 2 * one.halving.evaluations - base.halving.evaluations
    assert one.minutes == 2.0


def test_starts_and_minutes_through_the_cli(tmp_path: Path) -> None:
    """--start gives a candidate's searches a GP/NN best to start from (saved with the run),
    --minutes sizes the evaluations from the fixed rates (saved too), and a start for a layout
    that is not searched is a one-line error."""
    from mkalpha_mj.controllers.files import Controller, save_controller

    start = tmp_path / "gp_best.json"
    save_controller(Controller.from_table([1] * 16, "101000010000010"), start)
    out = tmp_path / "d"
    args = ["--budget", "smoke", "--backend", "serial", "--set", f"candidates={CANDIDATES}"]
    done = subprocess.run(
        [*CLI, *args, "--minutes", "0.1", "--start", str(start), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    meta = json.loads((out / "config.json").read_text())
    assert meta["starts"] == {"101000010000010": [[str(start), [1] * 16]]}
    assert meta["config"]["minutes"] == 0.1 and meta["config"]["halving"]["evaluations"] == 2
    other = tmp_path / "other.json"
    save_controller(Controller.from_table([0] * 16, "111000000000001"), other)
    bad = subprocess.run(
        [*CLI, *args, "--start", str(other), "--out", str(tmp_path / "never")], capture_output=True, text=True
    )
    assert bad.returncode == 2 and "not one of the layouts searched" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1 and not (tmp_path / "never").exists()


def test_layout_workers_give_the_same_bytes(tmp_path: Path) -> None:
    """Whole layout searches run side by side in two worker processes write the same files
    (timing.json aside) as one by one in this process."""
    one, two = tmp_path / "one", tmp_path / "two"
    for out, extra in ((one, []), (two, ["--layout-workers", "2"])):
        done = subprocess.run([*CLI, *SMOKE_1, *extra, "--out", str(out)], capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
    for name in sorted(p.name for p in one.iterdir() if p.name != "timing.json"):
        assert (one / name).read_bytes() == (two / name).read_bytes(), name
