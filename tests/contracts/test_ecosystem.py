"""Fitting the ecosystem (docs/decisions.md D16): declared dependencies, optional parts, help texts,
progress."""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _pyproject() -> dict:  # type: ignore[type-arg]
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_directly_imported_packages_are_declared_and_exact_pins_give_a_reason() -> None:
    """labmaze, scipy, dm_env and tqdm (imported by mkalpha_mj) are dependencies of their own;
    ray, deap and the Gymnasium packages are optional extras; every exact pin (==) has a
    comment line above it saying why."""
    project = _pyproject()["project"]
    names = {re.split(r"[<>=\[ ]", d, maxsplit=1)[0] for d in project["dependencies"]}
    assert {"labmaze", "scipy", "dm-env", "tqdm", "mujoco", "dm-control", "rerun-sdk"} <= names
    assert "ray" not in names and "deap" not in names
    extras = project["optional-dependencies"]
    assert any(d.startswith("ray") for d in extras["ray"])
    assert {d.split(">")[0] for d in extras["gym"]} >= {"gymnasium", "shimmy"}
    assert any(d.startswith("rerun-sdk[catalog]") for d in extras["recordings"])
    lines = (ROOT / "pyproject.toml").read_text().splitlines()
    for i, line in enumerate(lines):
        if "==" in line and line.strip().startswith('"') and "[" not in line.split("==")[0]:
            assert lines[i - 1].strip().startswith("#"), f"exact pin without a reason: {line.strip()}"


def test_bench_without_deap_skips_that_figure_with_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """With deap not importable, the bench's GA figures come without ga_vs_deap (None) and one
    line on stderr says so (on main: a ModuleNotFoundError traceback)."""
    from mkalpha_mj.benchmarks import bench

    monkeypatch.setitem(sys.modules, "deap", None)
    figures = bench.ga_figures(True, lambda _text: None)
    assert figures["ga_vs_deap"] is None
    assert figures["ga_evals_per_s"] is not None and figures["ga_evals_per_s"] > 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "deap is not installed" in err[0]


# ------------------------------------------------------------------- progress
def test_piped_progress_is_a_line_every_few_seconds_with_rate_and_time_left() -> None:
    """Not on a terminal: a phase's first and last update and at most one line per interval
    in between (a 5,000-update run is a handful of lines, not 500), each with the rate and
    the time left; a line without a count is written as it is."""
    import io

    from mkalpha_mj.util.progress import ProgressPrinter

    out = io.StringIO()
    printer = ProgressPrinter(stream=out, interval_s=3600.0, tty=False)
    for done in range(0, 5001, 10):
        printer(f"evolve gp: {done}/5000 evaluations, best 1.00")
    printer("record: a note")
    printer("ga literal: 1/10 evaluations")
    lines = out.getvalue().splitlines()
    assert len(lines) == 4, lines
    assert lines[0].startswith("evolve gp: 0/5000") and lines[1].startswith("evolve gp: 5000/5000")
    assert "evaluations/s" in lines[1] and "100%" in lines[1]
    assert lines[2] == "record: a note"
    assert lines[3].startswith("ga literal: 1/10")


def test_terminal_progress_is_a_tqdm_bar_and_quiet_writes_nothing() -> None:
    """On a terminal the count drives one tqdm bar (carriage returns, percentage, rate);
    disabled (-q), nothing is written at all."""
    import io

    from mkalpha_mj.util.progress import ProgressPrinter

    out = io.StringIO()
    with ProgressPrinter(stream=out, tty=True) as printer:
        for done in range(0, 101, 20):
            printer(f"online: minute {done}/100, collisions 0")
    text = out.getvalue()
    assert "\r" in text and "100%" in text and "minutes/s" in text and text.endswith("\n")
    silent = io.StringIO()
    quiet = ProgressPrinter(enabled=False, stream=silent, tty=True)
    quiet("online: minute 1/100")
    quiet("a line")
    quiet.close()
    assert silent.getvalue() == ""


def test_cli_quiet_silences_progress_and_piped_progress_has_lines(tmp_path: Path) -> None:
    """`mkalpha record` piped: progress lines on stderr; `mkalpha -q record`: none."""
    import json
    import os
    import subprocess

    controller = tmp_path / "c.json"
    controller.write_text(
        json.dumps(
            {
                "kind": "table",
                "layout": "101000010000010",
                "table": [0, 1, 2, 1, 2, 1, 2, 1, 3, 1, 2, 1, 2, 1, 2, 1],
                "provenance": {"seed": 0},
            }
        )
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl"}
    base = [sys.executable, "-m", "mkalpha_mj.cli"]
    args = ["record", str(controller), "--arena", "box", "--steps", "5", "-o", str(tmp_path / "e.rrd")]
    loud = subprocess.run([*base, *args], capture_output=True, text=True, env=env, check=False)
    quiet = subprocess.run([*base, "-q", *args], capture_output=True, text=True, env=env, check=False)
    assert loud.returncode == 0 and quiet.returncode == 0, loud.stderr + quiet.stderr
    assert "record:" in loud.stderr
    assert quiet.stderr == ""


# ----------------------------------------------------------------------- help
STUDY_SCRIPTS = [
    "demo",
    "report",
    "ga_sensor_layout",
    "gp_vs_nn",
    "offline_vs_online",
    "gp_exploration",
    "gp_layout_vs_uniform",
    "gp_robustness",
    "conclusive",
    "codesign_landscape",
    "fidelity",
    "planar_walls",
    "ga_speed",
]


@pytest.mark.parametrize("name", STUDY_SCRIPTS)
def test_every_study_option_has_help_and_shows_its_default(name: str) -> None:
    """Each study script's options (but --help) have a help text, and every option whose
    default is a value (not None or False) shows it in the help."""
    import argparse
    import contextlib
    import io

    from helpers.common import load_study

    module = load_study(name)
    captured: list[argparse.ArgumentParser] = []
    original = argparse.ArgumentParser.parse_args

    def grab(self: argparse.ArgumentParser, *a: object, **k: object) -> object:
        captured.append(self)
        raise SystemExit(0)

    argparse.ArgumentParser.parse_args = grab  # type: ignore[method-assign,assignment]
    try:
        with contextlib.suppress(SystemExit):
            module.main(["--help"])
    finally:
        argparse.ArgumentParser.parse_args = original  # type: ignore[method-assign]
    assert captured, f"{name}.main built no parser"
    parser = captured[0]
    text = io.StringIO()
    parser.print_help(text)
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        assert action.help, f"{name}: {action.option_strings} has no help"
        if action.default is not None and action.default is not False:
            assert "default" in parser.formatter_class("x")._get_help_string(action), (  # type: ignore[attr-defined]
                f"{name}: {action.option_strings} does not show its default"
            )


def _cli_help(*args: str) -> str:
    import contextlib
    import io

    from mkalpha_mj import cli

    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.suppress(SystemExit):
        cli.main([*args, "--help"])
    return out.getvalue()


def test_cli_help_points_to_files_that_exist_and_every_command_is_described() -> None:
    """`mkalpha --help` names no DESIGN.md (the repo has none) and every file it names exists;
    mjcf, evaluate and bench have a description beyond their one-line help; view shows no
    --seed (it draws nothing at random)."""
    top = _cli_help()
    assert "DESIGN.md" not in top
    for name in re.findall(r"[\w/]+\.md", top):
        assert (ROOT / name).exists(), name
    for command, words in (("mjcf", "qpos0"), ("evaluate", "--json"), ("bench", "deap")):
        assert words in _cli_help(command), command
    assert "--seed" not in _cli_help("view")


# ------------------------------------------------------------------ scale-out
def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_for_port(port: int, proc: Any, timeout_s: float) -> None:
    import socket
    import time

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert proc.poll() is None, "ray start --head exited early"
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                time.sleep(2.0)  # the GCS listens before the raylet has registered
                return
        time.sleep(0.2)
    raise AssertionError(f"the Ray head did not listen on 127.0.0.1:{port}")


def _stop_group(proc: Any) -> None:
    import os
    import signal
    import subprocess

    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=60)
            return
        except subprocess.TimeoutExpired:
            continue


def test_joining_a_ray_cluster_gives_the_serial_results(tmp_path: Path) -> None:
    """A Ray head started apart on 127.0.0.1 (as on another machine: `ray start --head`), joined
    with `evaluate --backend ray --address 127.0.0.1:PORT`, gives the same `evaluate --json` as
    the serial backend, timing aside. The head is stopped in any case."""
    import importlib.util
    import json
    import os
    import secrets
    import shutil
    import subprocess

    from helpers.common import require

    have_ray = importlib.util.find_spec("ray") is not None
    require(have_ray, "ray is not installed (the ray extra; make test installs it)")
    ray_cli = shutil.which("ray", path=str(Path(sys.executable).parent)) or shutil.which("ray")
    require(ray_cli is not None, "the ray command is not installed")
    assert ray_cli is not None
    controller = tmp_path / "c.json"
    controller.write_text(
        json.dumps(
            {
                "kind": "table",
                "layout": "101000010000010",
                "table": [0, 1, 2, 1, 2, 1, 2, 1, 3, 1, 2, 1, 2, 1, 2, 1],
                "provenance": {"seed": 0},
            }
        )
    )
    port = _free_port()
    temp = Path("/tmp") / f"mkray{port}"  # ray's socket paths must stay short
    # A recent Ray (2.61 here) starts a head only with a token (token authentication is its
    # default); head and client read the same one from RAY_AUTH_TOKEN_PATH, as every machine of
    # a cluster would (older Rays ignore it). docs/cli.md, "Running a study across machines".
    token = tmp_path / "ray_auth_token"
    token.write_text(secrets.token_hex(32), encoding="utf-8")
    token.chmod(0o600)
    env = {
        **os.environ,
        "PYTHONPATH": str(ROOT),
        "MUJOCO_GL": "egl",
        "RAY_USAGE_STATS_ENABLED": "0",
        "RAY_AUTH_TOKEN_PATH": str(token),
    }
    head = [
        ray_cli, "start", "--head", "--node-ip-address", "127.0.0.1", "--port", str(port),
        "--num-cpus", "1", "--include-dashboard", "false", "--temp-dir", str(temp),
        "--disable-usage-stats",
    ]  # fmt: skip
    evaluate = [sys.executable, "-m", "mkalpha_mj.cli", "-q", "evaluate", str(controller)]
    evaluate += ["--arena", "box", "--runs", "2", "--steps", "40", "--seed", "3", "--json"]
    # --block keeps `ray start` in the foreground, owning the head's processes: stopping it (by
    # its own process group, never `ray stop`, which would end every Ray on the machine) stops
    # exactly this head.
    proc = subprocess.Popen(
        [*head, "--block"],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,
    )
    try:
        _wait_for_port(port, proc, 180.0)
        joined = subprocess.run(
            [*evaluate, "--backend", "ray", "--address", f"127.0.0.1:{port}"],
            capture_output=True,
            text=True,
            env=env,
            timeout=300,
            check=False,
        )
    finally:
        _stop_group(proc)
        shutil.rmtree(temp, ignore_errors=True)
    assert joined.returncode == 0, joined.stderr
    serial = subprocess.run(
        [*evaluate, "--backend", "serial"], capture_output=True, text=True, env=env, timeout=300, check=True
    )
    a, b = json.loads(joined.stdout), json.loads(serial.stdout)
    a.pop("timing", None)
    b.pop("timing", None)
    assert a == b
    assert a["runs"] and len(a["runs"]) == 2
