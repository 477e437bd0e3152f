"""The study scripts under the CLI's contract (docs/studies.md): bounded options with one-line
errors and exit status 2, Ctrl-C without a traceback, output folders owned by one study, runs
kept under ``--out``, and a report that reads only committed files."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from helpers.common import load_study

from studies.common.contract import OWNER_FILE, run_study

REPO = Path(__file__).resolve().parents[2]


def _one_line_error(capsys: pytest.CaptureFixture[str], name: str) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "Traceback" not in err[0] and f"{name}" in err[0] and "error" in err[0], err
    return err[0]


@pytest.mark.parametrize(
    ("study", "argv", "names"),
    [
        ("gp_vs_nn", ["--seeds", "-1"], "-1"),
        ("gp_vs_nn", ["--seeds", "0"], "0"),
        ("gp_vs_nn", ["--seed-list", "1", "1"], "twice"),
        ("gp_vs_nn", ["--workers", "0"], "0"),
        ("gp_vs_nn", ["--backend", "bogus"], "bogus"),
        ("gp_vs_nn", ["--test-runs", "-5"], "-5"),
        ("gp_vs_nn", ["--out", "/proc/x"], "/proc/x"),
        ("gp_exploration", ["--eval-runs", "-3"], "-3"),
        ("gp_exploration", ["--eval-seed", "-1"], "-1"),
        ("gp_robustness", ["--episodes", "0"], "0"),
        ("offline_vs_online", ["--minutes", "0"], "0"),
        ("offline_vs_online", ["--seeds", "x"], "x"),
        ("demo", ["--seed", "-1"], "-1"),
        ("demo", ["--workers", "100000"], "100000"),
    ],
)
def test_bad_option_is_one_line_and_exit_2(
    study: str,
    argv: list[str],
    names: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """A bad value is one line on stderr naming it, exit status 2, and nothing written."""
    monkeypatch.chdir(tmp_path)
    module = load_study(study)
    assert run_study(study, module.main, ["--budget", "smoke", *argv]) == 2
    assert names in _one_line_error(capsys, study)
    assert list(tmp_path.iterdir()) == []


def test_another_studys_folder_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A folder whose marker (or config.json) names another study is refused before any work, so
    one study never replaces another's summary.md and config.json."""
    owned = tmp_path / "vs"
    owned.mkdir()
    (owned / "config.json").write_text('{"study": "gp_vs_nn", "budget": "smoke", "seeds": 1}\n')
    before = sorted(p.name for p in owned.iterdir())
    module = load_study("gp_exploration")
    argv = ["--budget", "smoke", "--seeds", "1", "--out", str(owned), "--backend", "serial"]
    assert run_study("gp_exploration", module.main, argv) == 2
    assert "gp_vs_nn" in _one_line_error(capsys, "gp_exploration")
    assert sorted(p.name for p in owned.iterdir()) == before

    marked = tmp_path / "marked"
    marked.mkdir()
    (marked / OWNER_FILE).write_text("demo\n")
    module = load_study("gp_vs_nn")
    assert run_study("gp_vs_nn", module.main, ["--budget", "smoke", "--out", str(marked)]) == 2
    assert "'demo'" in _one_line_error(capsys, "gp_vs_nn")


def test_runs_go_under_out_when_out_is_elsewhere(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """With ``--out`` elsewhere (or at a budget other than the committed one) a GP study's runs are
    made under its output folder, never in the shared ``logs/.../runs``; the folder gets its marker."""
    from studies.common.options import parse_study_args, study_parser

    monkeypatch.chdir(tmp_path)
    shared = Path("logs/gp_layout_vs_uniform/runs")
    ap = study_parser("doc", Path("logs/gp_exploration"), shared, Path("logs/gp_paper_run"), "n", "runs")
    args = parse_study_args(ap, ["--budget", "smoke", "--out", str(tmp_path / "else")])
    assert args.runs == tmp_path / "else" / "runs"
    assert (tmp_path / "else" / OWNER_FILE).read_text() == "gp_exploration\n"
    args = parse_study_args(ap, ["--budget", "smoke"])
    assert args.runs == Path("logs/gp_exploration/budget_smoke/runs")
    args = parse_study_args(ap, [])
    assert args.runs == shared
    assert not shared.exists()


def _as_from_a_terminal() -> None:
    """In the child before exec: Ctrl-C deliverable and at its default, as a shell's foreground
    command gets it; a test worker's process may have inherited SIGINT blocked or ignored (a
    full parallel run once left the study unaware of the signal: exit 0)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_sigint_is_one_line_without_traceback(tmp_path: Path) -> None:
    """Ctrl-C during a study's runs prints one line, no traceback, and exits 130. The study is one
    of minutes (budget quick), so on a loaded machine the signal cannot come after its end (a smoke
    study, a few seconds, once finished before this process sent it: exit 0)."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "MUJOCO_GL": "egl"}
    argv = [sys.executable, str(REPO / "studies" / "gp_vs_nn.py"), "--budget", "quick", "--seeds", "1"]
    proc = subprocess.Popen(
        [*argv, "--backend", "serial", "--out", str(tmp_path / "o")],
        cwd=tmp_path,
        env=env,
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        preexec_fn=_as_from_a_terminal,
    )
    assert proc.stderr is not None
    first = proc.stderr.readline()  # the first run's progress line: the study is working
    assert "gp_vs_nn: gp seed 0" in first, first
    assert proc.poll() is None  # still running: the signal reaches it
    status = Path(f"/proc/{proc.pid}/status")
    masks = [ln for ln in status.read_text().splitlines() if ln.startswith(("SigBlk", "SigIgn", "SigCgt"))]
    proc.send_signal(signal.SIGINT)
    rest = proc.stderr.read()
    assert proc.wait(timeout=60) == 130, (rest, masks)
    assert "Traceback" not in rest and rest.strip().splitlines() == ["gp_vs_nn: interrupted"], rest


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True, text=True).stdout


def test_demo_and_report_leave_a_clone_unchanged(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """In a clone-like folder (committed logs, the repository's .gitignore), a smoke demo, an
    unfinished local run and two report runs leave ``git status`` empty: the demo writes only
    ignored folders (its own REPORT.md beside it, never logs/REPORT.md), and the report reads only
    committed files, so it is byte-identical to the committed one each time."""
    clone = tmp_path / "clone"
    (clone / "logs").mkdir(parents=True)
    shutil.copy(REPO / ".gitignore", clone / ".gitignore")
    shutil.copytree(REPO / "logs" / "ga_sensor_layout", clone / "logs" / "ga_sensor_layout")
    shutil.copytree(REPO / "tests" / "golden" / "gp_smoke", clone / "logs" / "gp_exploration" / "run0")
    monkeypatch.chdir(clone)
    report = load_study("report")
    _git(clone, "init", "-q")
    for message in ("committed logs", "their report"):
        _git(clone, "add", "-A")
        _git(clone, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", message)
        assert report.main([]) == 0
    assert _git(clone, "status", "--porcelain") == ""
    committed = (clone / "logs" / "REPORT.md").read_bytes()

    # an unfinished local run beside the committed ones (ignored budget folder)
    local = clone / "logs" / "gp_exploration" / "budget_smoke" / "runs" / "smoke" / "gp" / "seed_0"
    shutil.copytree(REPO / "tests" / "golden" / "gp_smoke", local)
    (local / "history.csv").unlink()
    demo = load_study("demo")
    assert demo.main(["--budget", "smoke", "--backend", "serial"]) == 0
    out = clone / "logs" / "demo" / "budget_smoke"
    assert "## The demo (`make demo`)" in (out / "REPORT.md").read_text()
    assert "not run yet: `make demo`" not in (out / "REPORT.md").read_text()
    for _ in range(2):
        assert report.main([]) == 0
        assert (clone / "logs" / "REPORT.md").read_bytes() == committed
    assert _git(clone, "status", "--porcelain") == ""
    assert "Not committed: `make demo`" in committed.decode()


def test_committed_folder_is_rewritten_only_at_its_budget(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A folder of committed (git-tracked) results is written only by its own study at its committed
    budget and default folder: a larger budget pointed there with ``--out``, or another study's
    ``--out``, is refused in one line with nothing changed; a smaller budget goes to budget_<b>."""
    from studies.common.options import study_out

    monkeypatch.chdir(tmp_path)
    held = Path("logs/gp_vs_nn")
    held.mkdir(parents=True)
    (held / "summary.md").write_text("committed\n")
    (held / "config.json").write_text('{"study": "gp_vs_nn", "budget": "quick", "seeds": 5}\n')
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", "-A")
    _git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "results")
    assert study_out(held, "quick", "quick", None, 5) == held
    assert study_out(held, "quick", "smoke", None, 1) == held / "budget_smoke"
    with pytest.raises(ValueError, match="holds committed results"):
        study_out(held, "quick", "paper", held, 5)
    module = load_study("gp_vs_nn")
    assert run_study("gp_vs_nn", module.main, ["--budget", "paper", "--out", str(held)]) == 2
    assert "holds committed results" in _one_line_error(capsys, "gp_vs_nn")
    demo = load_study("demo")
    assert run_study("demo", demo.main, ["--budget", "smoke", "--out", "logs"]) == 2
    assert "holds committed results" in _one_line_error(capsys, "demo")
    assert _git(tmp_path, "status", "--porcelain") == ""


def test_committed_report_is_what_report_py_renders() -> None:
    """``logs/REPORT.md`` is exactly what ``studies/report.py`` renders from the committed logs
    today (local runs, demos and smoke folders beside them change nothing)."""
    report = load_study("report")
    logs = REPO / "logs"
    assert report.render_report(logs, logs) == (logs / "REPORT.md").read_text(encoding="utf-8")
