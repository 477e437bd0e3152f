"""Controller evolution runs (docs/decisions.md D9.1-D9.3, D10.1): determinism, checkpoints."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers.event_log import EventLog

from mkalpha_mj import cli
from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.evolve.controllers.config import EvolutionConfig
from mkalpha_mj.evolve.controllers.run import read_history, run_evolution
from mkalpha_mj.evolve.loop.files import CheckpointError

CLI = [sys.executable, "-m", "mkalpha_mj.cli", "-q", "evolve"]


def _run(kind: str, seed: int, out: Path, **kw: object) -> None:
    config = EvolutionConfig.preset(kind, "smoke", **kw)  # type: ignore[arg-type]
    run_evolution(config, seed, out, backend="serial")


def test_smoke_runs_are_deterministic_per_seed(tmp_path: Path) -> None:
    """The same seed gives byte-identical history.csv and best controller; another seed differs."""
    _run("gp", 3, tmp_path / "a")
    _run("gp", 3, tmp_path / "b")
    _run("gp", 4, tmp_path / "c")
    for name in ("history.csv", "best_controller.json"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    assert (tmp_path / "a" / "history.csv").read_bytes() != (tmp_path / "c" / "history.csv").read_bytes()


def test_run_files_follow_the_contract(tmp_path: Path) -> None:
    """history.csv has one row per generation equivalent of 50; best_controller.json is a gp file
    whose table matches its expression; config.json holds the whole config and the seed."""
    _run("gp", 0, tmp_path / "gp")
    rows = read_history(tmp_path / "gp" / "history.csv")
    assert [int(r["evaluations"]) for r in rows] == [50, 100, 150]
    assert {
        "best_fitness",
        "mean_fitness",
        "best_area_covered",
        "best_collisions",
        "count_cache_hits",
    } <= set(rows[0])
    best = load_controller(tmp_path / "gp" / "best_controller.json")
    assert best.kind == "gp" and best.expr and best.provenance["seed"] == 0
    config = json.loads((tmp_path / "gp" / "config.json").read_text())
    assert config["seed"] == 0 and config["config"]["scene"]["task"]["decisions"] == 60
    assert float(rows[-1]["best_fitness"]) == pytest.approx(best.provenance["fitness"])


def test_the_neural_baseline_runs_through_the_same_loop(tmp_path: Path) -> None:
    """`evolve nn` writes the same files, with an nn controller file holding 184 weights."""
    _run("nn", 1, tmp_path / "nn")
    best = load_controller(tmp_path / "nn" / "best_controller.json")
    assert best.kind == "nn" and best.weights is not None and len(best.weights) == 184
    assert len(read_history(tmp_path / "nn" / "history.csv")) == 3


def _wait_for_checkpoint(path: Path, proc: subprocess.Popen[bytes], at_least: int) -> int:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError("the run finished before it could be killed")
        try:
            done = json.loads(path.read_text())["evaluations"]
        except (OSError, ValueError, KeyError):
            done = 0
        if done >= at_least:
            return int(done)
        time.sleep(0.02)
    raise AssertionError("no checkpoint appeared")


def test_sigkill_then_resume_ends_like_an_uninterrupted_run(tmp_path: Path) -> None:
    """A run killed with SIGKILL mid-way and resumed ends with exactly the best controller and
    history.csv of an uninterrupted run with the same seed (cache hit counts included)."""
    args = ["gp", "--budget", "smoke", "--evaluations", "600", "--seed", "5", "--backend", "serial"]
    full = tmp_path / "full"
    subprocess.run([*CLI, *args, "--out", str(full)], check=True, capture_output=True)
    cut = tmp_path / "cut"
    proc = subprocess.Popen(
        [*CLI, *args, "--out", str(cut)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    done = _wait_for_checkpoint(cut / "checkpoint" / "checkpoint.json", proc, 150)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert done < 600
    assert not (cut / "best_controller.json").exists()
    resumed = subprocess.run(
        [*CLI, "gp", "--resume", str(cut), "--backend", "serial"], capture_output=True, text=True, check=False
    )
    assert resumed.returncode == 0, resumed.stderr
    for name in ("history.csv", "best_controller.json"):
        assert (cut / name).read_bytes() == (full / name).read_bytes(), name


def test_foreign_or_corrupt_checkpoints_are_refused_and_nothing_is_overwritten(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Resuming from a corrupt checkpoint, from another run's checkpoint, or starting a new run
    over an old one are one-line errors that leave every file as it was."""
    _run("gp", 1, tmp_path / "a")
    _run("gp", 2, tmp_path / "b")
    ckpt_a = tmp_path / "a" / "checkpoint" / "checkpoint.json"
    ckpt_b = tmp_path / "b" / "checkpoint" / "checkpoint.json"
    ckpt_a.write_bytes(ckpt_b.read_bytes())  # b's checkpoint in a's directory: foreign
    before = {p: p.read_bytes() for p in (tmp_path / "a").rglob("*") if p.is_file()}
    with pytest.raises(CheckpointError, match="another config or seed"):
        run_evolution(EvolutionConfig(), 0, tmp_path / "a", resume=True, backend="serial")
    ckpt_a.write_text('{"format": "mkalpha-checkpoint/2", "fingerprint"')
    before[ckpt_a] = ckpt_a.read_bytes()
    with pytest.raises(CheckpointError, match="corrupt"):
        run_evolution(EvolutionConfig(), 0, tmp_path / "a", resume=True, backend="serial")
    with pytest.raises(CheckpointError, match="already holds a run"):
        _run("gp", 1, tmp_path / "a")
    after = {p: p.read_bytes() for p in (tmp_path / "a").rglob("*") if p.is_file()}
    assert after == before
    capsys.readouterr()
    assert cli.main(["-q", "evolve", "gp", "--resume", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["gp", "--budget", "smoke", "--evaluations", "10"], "smaller than the population"),
        (["gp", "--layout", "111110000000000"], "the robot carries at most 4"),
        (["gp", "--resume", "/nonexistent/run"], "config.json is missing"),
        (["gp", "--budget", "smoke", "--backend", "gpu"], "unknown backend"),
    ],
)
def test_bad_evolve_options_are_one_line(
    args: list[str], match: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Impossible budgets, layouts, resumes and backends: exit 2 with one stderr line."""
    assert cli.main(["-q", "evolve", *args, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and match in lines[0], err


def test_record_writes_the_curves_and_the_best_episode(tmp_path: Path) -> None:
    """`evolve --record FILE.rrd` writes a valid recording holding the fitness curves of every
    generation equivalent and an episode of the best controller."""
    from mkalpha_mj import recording

    rrd = tmp_path / "run.rrd"
    config = EvolutionConfig.preset("gp", "smoke")
    run_evolution(
        config,
        0,
        tmp_path / "run",
        backend="serial",
        observers=[recording.RunRecording(rrd, name="evolve gp")],
    )
    recording.verify_rrd(rrd)
    text = subprocess.run(
        [str(Path(sys.executable).parent / "rerun"), "rrd", "print", str(rrd)],
        capture_output=True,
        text=True,
        check=False,
    ).stdout
    assert "evolution/best_fitness" in text and "world/robot" in text


@pytest.mark.filterwarnings("ignore:RRD file has no footer")  # the receiver is stopped, not closed
def _stop_viewer(server: subprocess.Popen[bytes]) -> None:
    """End the receiving viewer: SIGINT, then SIGKILL if it has not exited within 30 s.

    The viewer streams what it receives into its ``--save`` file as it arrives (a
    SIGKILLed viewer's file reads back whole), and under load it has been seen to hang
    on SIGINT for over 10 minutes, so the test never waits on its shutdown.
    """
    os.killpg(server.pid, signal.SIGINT)
    try:
        server.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(server.pid, signal.SIGKILL)
        server.wait(timeout=30)


def test_evolve_streams_its_recording_live_with_connect(tmp_path: Path) -> None:
    """`evolve --record FILE.rrd --connect PORT` writes the file and streams every generation
    row and the best episode to a gRPC receiver on 127.0.0.1:PORT (a viewer's place); the
    generation rows carry no step (their own timeline). --connect without --record is a
    one-line error."""
    import socket

    from rerun.chunk import RrdReader

    from mkalpha_mj import cli, recording

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    received = tmp_path / "received.rrd"
    server = subprocess.Popen(
        [str(recording.viewer_binary()), "--bind", "127.0.0.1", "--port", str(port), "--save", str(received)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.1)
        rrd = tmp_path / "run.rrd"
        args = ["-q", "evolve", "gp", "--budget", "smoke", "--backend", "serial", "-o", str(tmp_path / "run")]
        assert cli.main([*args, "--record", str(rrd), "--connect", str(port)]) == 0
        time.sleep(2.0)
    finally:
        _stop_viewer(server)
    recording.verify_rrd(rrd)
    history = list(csv.DictReader((tmp_path / "run" / "history.csv").open()))

    def generations(path: Path) -> list[int]:
        out = []
        for chunk in RrdReader(path).stream():
            if chunk.entity_path == "/evolution/best_fitness" and not chunk.is_static:
                batch = chunk.to_record_batch()
                assert "step" not in batch.schema.names
                out += batch.column("generation").to_pylist()
        return sorted(out)

    assert generations(rrd) == generations(received) == list(range(len(history)))
    assert any(c.entity_path == "/world/robot" for c in RrdReader(received).stream())
    assert cli.main([*args[:-1], str(tmp_path / "other"), "--connect"]) == 2


def test_observers_get_start_every_row_finish_and_close(tmp_path: Path) -> None:
    """A run tells each observer: on_start (no rows on a fresh run), on_progress for each
    status line (the lines the progress callback gets), on_generation for every history row
    in order, on_finish with the saved best controller, then close; the files are those of a
    run without observers."""
    log = EventLog()
    lines: list[str] = []
    config = EvolutionConfig.preset("gp", "smoke")
    result = run_evolution(
        config, 0, tmp_path / "a", backend="serial", observers=[log], progress=lines.append
    )
    run_evolution(config, 0, tmp_path / "b", backend="serial")
    assert log.kinds() == ["start", *["generation"] * len(result.history), "finish", "close"]
    kinds = log.kinds(progress=True)
    assert kinds[0] == "start" and kinds[-2:] == ["finish", "close"] and "progress" in kinds
    assert log.calls[0][1] == []
    assert log.lines == lines and all(line.startswith("evolve gp: ") for line in lines)
    assert log.rows() == result.history
    best, episode = log.finish()
    assert best == load_controller(tmp_path / "a" / "best_controller.json") and callable(episode)
    for name in ("history.csv", "best_controller.json", "config.json"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
