"""Kills, locks, full disks and resumed state (docs/decisions.md D17).

Each test states the invariant it checks: worker processes never outlive the
CLI (SIGKILL or SIGTERM), one run directory serves one process, a recording
that cannot be finished leaves no file, and a resumed run trusts nothing its
files say that fresh input could not say.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from mkalpha_mj import cli
from mkalpha_mj.evolve.loop.files import content_digest
from mkalpha_mj.util import safe_io
from mkalpha_mj.util.lifecycle import lock_directory
from mkalpha_mj.world.config import Scene

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl", "PYTHONHASHSEED": "0"}
SMOKE = ["evolve", "gp", "--budget", "smoke", "--backend", "serial"]


def run_cli(argv: list[str]) -> tuple[int, str]:
    """``cli.main`` in-process: exit status and stderr."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = cli.main(argv)
    return rc, err.getvalue()


def _descendants(pid: int) -> set[int]:
    """All live descendants of ``pid``, from /proc/<pid>/task/*/children."""
    found: set[int] = set()
    todo = [pid]
    while todo:
        p = todo.pop()
        for task in Path(f"/proc/{p}/task").glob("*"):
            with contextlib.suppress(OSError):
                for child in (task / "children").read_text().split():
                    if int(child) not in found:
                        found.add(int(child))
                        todo.append(int(child))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished smoke run (serial backend)."""
    out = tmp_path_factory.mktemp("hardening") / "base"
    rc, err = run_cli(["-q", *SMOKE, "-o", str(out)])
    assert rc == 0, err
    return out


# ---------------------------------------------------------------------- orphans
@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_workers_die_with_the_cli(tmp_path: Path, sig: int) -> None:
    """Killing `mkalpha evolve` with the process backend (SIGKILL or SIGTERM) leaves no
    process behind within a few seconds: no worker, no resource tracker, nothing holding the
    caller's pipes (communicate() returns); SIGTERM exits 143 with one stderr line."""
    argv = [sys.executable, "-m", "mkalpha_mj.cli", "-q", "evolve", "gp", "--budget", "quick"]
    argv += ["--backend", "process", "--workers", "2", "-o", str(tmp_path / "run")]
    proc = subprocess.Popen(argv, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        kids: set[int] = set()
        while time.monotonic() < deadline and proc.poll() is None:
            kids = _descendants(proc.pid)
            workers = [k for k in kids if b"spawn_main" in Path(f"/proc/{k}/cmdline").read_bytes()]
            if len(workers) >= 2:
                break
            time.sleep(0.1)
        assert proc.poll() is None and len(kids) >= 2, "the workers never started"
        os.kill(proc.pid, sig)
        _, err = proc.communicate(timeout=30)  # hangs if a survivor holds the pipes
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and any(_alive(k) for k in kids):
            time.sleep(0.1)
        assert not [k for k in kids if _alive(k)], "processes outlived the CLI"
        if sig == signal.SIGTERM:
            assert proc.returncode == 143
            assert [ln for ln in err.decode().splitlines() if "mkalpha" in ln] == [
                "mkalpha evolve: terminated"
            ]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


# ------------------------------------------------------------------------- lock
def test_a_run_directory_serves_one_process(tmp_path: Path) -> None:
    """While one process holds a run directory, a second `evolve` on it is refused in one
    line with exit 2, before writing anything; the lock creates no file."""
    out = tmp_path / "run"
    out.mkdir()
    with lock_directory(out):
        rc, err = run_cli(["-q", *SMOKE, "-o", str(out)])
    assert rc == 2 and err.strip().splitlines() == [
        f"mkalpha evolve: error: run directory {out} is in use by another mkalpha process"
    ]
    assert list(out.iterdir()) == []


def test_lock_is_held_across_processes(tmp_path: Path) -> None:
    """The lock is the kernel's (flock on the directory): another process cannot take it."""
    code = (
        "import sys; from mkalpha_mj.util.lifecycle import lock_directory\n"
        "try:\n    with lock_directory(sys.argv[1]): print('got it')\n"
        "except ValueError as e: print(e)\n"
    )
    with lock_directory(tmp_path):
        res = subprocess.run(
            [sys.executable, "-c", code, str(tmp_path)], env=ENV, capture_output=True, text=True, check=True
        )
    assert "in use by another mkalpha process" in res.stdout
    res = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)], env=ENV, capture_output=True, text=True, check=True
    )
    assert res.stdout.strip() == "got it"


# -------------------------------------------------------------------- full disk
def test_recording_on_a_full_disk_leaves_no_file(smoke_run: Path, tmp_path: Path) -> None:
    """`mkalpha record` onto a 64 kB tmpfs: exit 2, one stderr line, and no .rrd (corrupt or
    not) and no temporary file left; needs root to mount the tmpfs."""
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    disk = tmp_path / "full"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(disk)], check=False)
    if mounted.returncode != 0:
        pytest.skip("cannot mount a tmpfs here (a container without CAP_SYS_ADMIN)")
    try:
        rc, err = run_cli(
            ["-q", "record", str(smoke_run / "best_controller.json"), "-o", str(disk / "r.rrd")]
        )
        assert rc == 2, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"mkalpha record: error: rerun could not write {disk}")
        assert list(disk.iterdir()) == []
    finally:
        subprocess.run(["umount", str(disk)], check=False)


# ----------------------------------------------------------------------- resume
def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


def test_edited_checkpoint_is_refused(smoke_run: Path, tmp_path: Path) -> None:
    """A checkpoint edited to best_fitness = 1e9 fails its content digest: refused in one line,
    and the best controller's provenance keeps the true fitness."""
    run = _copy(smoke_run, tmp_path / "run")
    ckpt = run / "checkpoint" / "checkpoint.json"
    data = json.loads(ckpt.read_text())
    data["best_fitness"] = 1e9
    ckpt.write_text(json.dumps(data))
    before = (run / "best_controller.json").read_text()
    rc, err = run_cli(["-q", "evolve", "gp", "--resume", str(run), "--backend", "serial"])
    assert rc == 2 and "edited or damaged" in err and len(err.strip().splitlines()) == 1
    assert (run / "best_controller.json").read_text() == before


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("evaluations", -5, "evaluations = -5 is outside"),
        ("since_improvement", -1, "since_improvement = -1"),
        ("best_fitness", -1e6, "below the population's best"),
        ("fitness", ["nan"] * 50, "is not a fitness"),
    ],
)
def test_resigned_damage_is_refused(
    smoke_run: Path, tmp_path: Path, key: str, value: object, message: str
) -> None:
    """Damage hidden by a recomputed digest is still refused: counts, lengths and fitness values
    are checked against the run's config as strictly as fresh input."""
    run = _copy(smoke_run, tmp_path / "run")
    ckpt = run / "checkpoint" / "checkpoint.json"
    data = json.loads(ckpt.read_text())
    data[key] = value
    data["content_sha256"] = content_digest(data)
    ckpt.write_text(json.dumps(data))
    rc, err = run_cli(["-q", "evolve", "gp", "--resume", str(run), "--backend", "serial"])
    assert rc == 2 and message in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize(
    ("percept", "message"), [(999, "percept 999 is outside 0..15"), (-1, "percept -1 is outside")]
)
def test_journal_percepts_out_of_range_are_refused(
    smoke_run: Path, tmp_path: Path, percept: int, message: str
) -> None:
    """A cache.jsonl percept out of 0..2^N-1 is one line naming the journal's line (not an
    IndexError, nor "non-deterministic episode"), and the journal is left as it was."""
    run = _copy(smoke_run, tmp_path / "run")
    journal = run / "checkpoint" / "cache.jsonl"
    lines = journal.read_text().splitlines()
    first = json.loads(lines[0])
    first[2][0] = percept
    lines[0] = json.dumps(first)
    journal.write_text("\n".join(lines) + "\n")
    damaged = journal.read_bytes()
    rc, err = run_cli(["-q", "evolve", "gp", "--resume", str(run), "--backend", "serial"])
    assert rc == 2 and message in err and "line 1" in err, err
    assert journal.read_bytes() == damaged


@pytest.mark.parametrize(
    ("extra", "option"),
    [
        (["--seed", "99"], "--seed 99"),
        (["--layout", "uniform"], "--layout uniform"),
        (["--evaluations", "5000"], "--evaluations 5000"),
        (["--budget", "quick"], "--budget quick"),
        (["--no-relational"], "--no-relational given"),
    ],
)
def test_resume_refuses_conflicting_options(smoke_run: Path, extra: list[str], option: str) -> None:
    """`--resume DIR` with a run option that differs from the saved run's is refused in one
    line naming the option and the saved value."""
    rc, err = run_cli(["-q", "evolve", "gp", "--resume", str(smoke_run), *extra])
    assert rc == 2 and f"{option} conflicts with the saved run's" in err, err


def test_resume_accepts_the_saved_values(smoke_run: Path, tmp_path: Path) -> None:
    """Options equal to the saved ones, and execution options, are accepted on resume."""
    run = _copy(smoke_run, tmp_path / "run")
    rc, err = run_cli(
        [
            "-q",
            "evolve",
            "gp",
            "--resume",
            str(run),
            "--seed",
            "0",
            "--budget",
            "smoke",
            "--backend",
            "serial",
        ]
    )
    assert rc == 0, err


def test_resume_before_the_first_checkpoint_starts_afresh(smoke_run: Path, tmp_path: Path) -> None:
    """A run killed before its first checkpoint (config.json only, leftover temporaries) resumes
    by starting afresh from its saved config, ending exactly as the uninterrupted run; the
    leftover `.checkpoint.json.*.tmp` files are removed."""
    run = tmp_path / "run"
    (run / "checkpoint").mkdir(parents=True)
    (run / "config.json").write_text((smoke_run / "config.json").read_text())
    leftover = run / "checkpoint" / ".checkpoint.json.x1y2z3.tmp"
    leftover.write_text("{half a checkpoint")
    rc, err = run_cli(["-q", "evolve", "gp", "--resume", str(run), "--backend", "serial"])
    assert rc == 0, err
    assert not leftover.exists()
    assert (run / "best_controller.json").read_text() == (smoke_run / "best_controller.json").read_text()
    assert (run / "history.csv").read_text() == (smoke_run / "history.csv").read_text()


def test_rejected_options_leave_no_files(tmp_path: Path) -> None:
    """Options refused by any check (workers, seed, checkpoint interval, backend) leave the
    output directory uncreated: config.json is written only after all validation."""
    out = tmp_path / "ev"
    for extra in (["--workers", "0"], ["--workers", "-1"], ["--seed", "-1"], ["--checkpoint-every", "0"]):
        rc, _ = run_cli(["-q", *SMOKE, "-o", str(out), *extra])
        assert rc == 2 and not out.exists()
    rc, _ = run_cli(["-q", "evolve", "gp", "--budget", "smoke", "--backend", "gpu", "-o", str(out)])
    assert rc == 2 and not out.exists()


# --------------------------------------------------------------------- boundary
def test_outputs_are_tested_by_creating(tmp_path: Path) -> None:
    """An output is judged by creating a file, so /proc is unwritable even for root (os.access
    says otherwise), a file on the way is named, and nothing is left behind."""
    with pytest.raises(ValueError, match=r"cannot write /proc/x\.rrd"):
        safe_io.check_writable_output("/proc/x.rrd")
    (tmp_path / "f").write_text("")
    with pytest.raises(ValueError, match=r"f is not a directory"):
        safe_io.check_writable_output(tmp_path / "f" / "r.rrd")
    assert safe_io.check_writable_output(tmp_path / "new" / "deeper", directory=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


def test_a_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    """A FIFO given as a file is refused at once (reading it would block forever)."""
    fifo = tmp_path / "c.json"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="is not a regular file"):
        safe_io.read_json_file(fifo, 1000, "controller file")


def test_messages_cut_echoed_values() -> None:
    """A 4,000-digit constant is echoed as its first 40 characters and '...'."""
    rc, err = run_cli(["gp", "table", "1" * 4000])
    assert rc == 2 and "1" * 40 + "..." in err and "1" * 41 not in err


def test_busy_viewer_port_is_one_line(tmp_path: Path) -> None:
    """`view --web` with the viewer's port taken is a one-line error, not rerun's warning."""
    import socket

    from mkalpha_mj import recording
    from mkalpha_mj.sim import trace

    rrd = tmp_path / "r.rrd"
    recording.write_episode(trace.trace_recorded_episode([0] * 16, Scene(arena="box").with_decisions(5)), rrd)
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", 9876))
        except OSError:
            pytest.skip("port 9876 is already in use here")
        s.listen()
        rc, err = run_cli(["view", "--web", str(rrd)])
    assert rc == 2 and err.strip().splitlines() == [
        "mkalpha view: error: port 9876 on 127.0.0.1 is in use (another rerun viewer?); stop it and retry"
    ]


def _listening(port: int) -> bool:
    import socket

    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_view_web_stops_its_viewer(tmp_path: Path, sig: int) -> None:
    """SIGTERM (cleaned up like Ctrl-C) or SIGKILL (the viewer's parent-death signal) of
    `mkalpha view --web` stops the viewer: ports 9090 and 9876 are free within seconds."""
    from mkalpha_mj import recording
    from mkalpha_mj.sim import trace

    if _listening(9090) or _listening(9876):
        pytest.skip("a rerun viewer is already running here")
    rrd = tmp_path / "r.rrd"
    recording.write_episode(trace.trace_recorded_episode([0] * 16, Scene(arena="box").with_decisions(5)), rrd)
    argv = [sys.executable, "-m", "mkalpha_mj.cli", "view", "--web", str(rrd)]
    proc = subprocess.Popen(argv, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not _listening(9090):
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.2)
        assert _listening(9090), "the web viewer never listened"
        os.kill(proc.pid, sig)
        proc.communicate(timeout=30)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and (_listening(9090) or _listening(9876)):
            time.sleep(0.2)
        assert not _listening(9090) and not _listening(9876)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


# ------------------------------------------------- kills inside a resume's rewrite
class _CutError(Exception):
    """Raised from a run's progress line: the run stops there, its checkpoint kept."""


def _cut_after(evaluations: int):  # type: ignore[no-untyped-def]
    def progress(line: str) -> None:
        done = int(line.split(": ", 1)[1].split("/", 1)[0])
        if done > evaluations:
            raise _CutError

    return progress


def _climb_config():  # type: ignore[no-untyped-def]
    from mkalpha_mj.evolve.climb.config import ClimbConfig

    return ClimbConfig.preset("smoke", checkpoint_every=50)


def _cut_run(kind: str, out: Path) -> None:
    """A smoke run of ``kind`` stopped once past 50 evaluations (its first checkpoint kept)."""
    if kind == "climb":
        from mkalpha_mj.evolve.climb.run import run_climb

        with pytest.raises(_CutError):
            run_climb(_climb_config(), 0, out, backend="serial", progress=_cut_after(60))
    else:
        from mkalpha_mj.evolve.controllers.config import EvolutionConfig
        from mkalpha_mj.evolve.controllers.run import run_evolution

        config = EvolutionConfig.preset("gp", "smoke")
        with pytest.raises(_CutError):
            run_evolution(config, 0, out, backend="serial", progress=_cut_after(60))


def _full_run(kind: str, out: Path) -> None:
    if kind == "climb":
        from mkalpha_mj.evolve.climb.run import run_climb

        run_climb(_climb_config(), 0, out, backend="serial")
    else:
        rc, err = run_cli(["-q", *SMOKE, "-o", str(out)])
        assert rc == 0, err


@pytest.mark.parametrize("kind", ["gp", "climb"])
def test_sigkill_inside_the_journal_rewrite_loses_nothing(tmp_path: Path, kind: str) -> None:
    """A resume SIGKILLed inside the rewrite of its fitness-cache journal (the test hook kills
    the real process after the kept lines are written, before they replace the journal)
    leaves the journal as it was, and the next resume ends byte-identically to a run that
    was never interrupted (docs/hardening.md, "Resume")."""
    full, run = tmp_path / "full", tmp_path / "run"
    _full_run(kind, full)
    _cut_run(kind, run)
    journal = run / "checkpoint" / "cache.jsonl"
    before = journal.read_bytes()
    assert before and not (run / "best_controller.json").exists()
    argv = [sys.executable, "-m", "mkalpha_mj.cli", "-q", "evolve", kind, "--resume", str(run)]
    argv += ["--backend", "serial"]
    killed = subprocess.run(argv, env={**ENV, "MKALPHA_TEST_KILL_IN": "journal"}, capture_output=True)
    assert killed.returncode == -signal.SIGKILL, killed.stderr.decode()
    assert journal.read_bytes() == before  # not truncated: the rewrite went to a temporary
    assert list((run / "checkpoint").glob(".cache.jsonl.*.tmp"))  # the half-done rewrite
    resumed = subprocess.run(argv, env=ENV, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert not list((run / "checkpoint").glob(".*.tmp"))
    for name in ("best_controller.json", "history.csv", "checkpoint/cache.jsonl"):
        assert (run / name).read_bytes() == (full / name).read_bytes(), name


# ----------------------------------------------------------- climb: the same contract
@pytest.fixture(scope="module")
def climb_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished smoke climb (serial backend)."""
    out = tmp_path_factory.mktemp("climb") / "base"
    rc, err = run_cli(["-q", "evolve", "climb", "--budget", "smoke", "--backend", "serial", "-o", str(out)])
    assert rc == 0, err
    return out


@pytest.mark.parametrize(
    ("extra", "option"),
    [
        (["--seed", "99"], "--seed 99"),
        (["--evaluations", "5000"], "--evaluations 5000"),
        (["--layout", "uniform"], "--layout uniform"),
        (["--fidelity", "planar"], "--fidelity planar"),
        (["--budget", "quick"], "--budget quick"),
        (["--no-random-starts"], "--no-random-starts given"),
        (["--no-hand"], "--no-hand given"),
    ],
)
def test_climb_resume_refuses_conflicting_options(climb_run: Path, extra: list[str], option: str) -> None:
    """`evolve climb --resume DIR` with a run option that differs from the saved climb's is
    refused in one line naming the option and the saved value, as gp, nn and codesign are."""
    rc, err = run_cli(["-q", "evolve", "climb", "--resume", str(climb_run), *extra])
    assert rc == 2 and f"{option} conflicts with the saved run's" in err, err
    assert len(err.strip().splitlines()) == 1


def test_climb_resume_before_the_first_checkpoint_starts_afresh(climb_run: Path, tmp_path: Path) -> None:
    """A climb killed before its first checkpoint (config.json only) resumes afresh from its
    saved config and ends exactly as the uninterrupted climb."""
    run = tmp_path / "run"
    (run / "checkpoint").mkdir(parents=True)
    (run / "config.json").write_text((climb_run / "config.json").read_text())
    (run / "checkpoint" / ".checkpoint.json.abc.tmp").write_text("{half")
    rc, err = run_cli(["-q", "evolve", "climb", "--resume", str(run), "--backend", "serial"])
    assert rc == 0, err
    for name in ("best_controller.json", "history.csv", "climbs.csv"):
        assert (run / name).read_bytes() == (climb_run / name).read_bytes(), name
    assert not list((run / "checkpoint").glob(".*.tmp"))


def test_climb_directory_serves_one_process(climb_run: Path, tmp_path: Path) -> None:
    """While one process holds a climb's directory, a resume of it is refused in one line."""
    run = _copy(climb_run, tmp_path / "run")
    with lock_directory(run):
        rc, err = run_cli(["-q", "evolve", "climb", "--resume", str(run), "--backend", "serial"])
    assert rc == 2 and "is in use by another mkalpha process" in err, err


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["state"].update(best_fitness=999.0), "edited or damaged"),
        (lambda d: d["state"].update(used=10**30), "used = 1000000000000000000000000000000 is outside"),
        (lambda d: d["state"].update(next_start=-1), "next_start = -1 is outside"),
        (lambda d: d["state"].update(best_fitness="nan"), "is not a fitness"),
        (lambda d: d["state"]["history"][0].update(best_fitness="inf"), "is not a fitness"),
        (lambda d: d["state"].update(best_table=[7] * 16), "table entry 7 is outside"),
    ],
)
def test_climb_checkpoint_is_digest_and_range_checked(
    climb_run: Path, tmp_path: Path, edit: Any, message: str
) -> None:
    """A climb checkpoint edited (its digest differs), or damaged and re-signed (a NaN or
    infinite fitness, a count past the budget, a negative start, a command past 3), is
    refused in one line, and the best controller's provenance is left as it was."""
    run = _copy(climb_run, tmp_path / "run")
    ckpt = run / "checkpoint" / "checkpoint.json"
    data = json.loads(ckpt.read_text())
    edit(data)
    if message != "edited or damaged":
        data["content_sha256"] = content_digest(data)
    ckpt.write_text(json.dumps(data))
    before = (run / "best_controller.json").read_bytes()
    rc, err = run_cli(["-q", "evolve", "climb", "--resume", str(run), "--backend", "serial"])
    assert rc == 2 and message in err and len(err.strip().splitlines()) == 1, err
    assert (run / "best_controller.json").read_bytes() == before


# ------------------------------------------------------- outputs at their final path
@pytest.mark.parametrize("kind", ["gp", "climb", "codesign"])
@pytest.mark.parametrize("blocker", ["history.csv", "best_controller.json", "checkpoint"])
def test_run_files_are_checked_at_their_final_path(tmp_path: Path, kind: str, blocker: str) -> None:
    """A directory named history.csv or best_controller.json in the run folder, or a file named
    checkpoint, is refused in one line before any episode runs (nothing else is written)."""
    out = tmp_path / "run"
    out.mkdir()
    if blocker == "checkpoint":
        (out / blocker).write_text("")
    else:
        (out / blocker).mkdir()
    rc, err = run_cli(["-q", "evolve", kind, "--budget", "smoke", "--backend", "serial", "-o", str(out)])
    assert rc == 2 and blocker in err and len(err.strip().splitlines()) == 1, err
    assert sorted(p.name for p in out.iterdir()) == [blocker]


def _chattr(flag: str, path: Path) -> bool:
    """``chattr flag path``; False where the file system or the user cannot."""
    import shutil

    if shutil.which("chattr") is None:
        return False
    return subprocess.run(["chattr", flag, str(path)], capture_output=True).returncode == 0


@pytest.mark.parametrize("command", ["mjcf", "record", "evolve", "bench"])
def test_an_immutable_output_is_refused_before_the_work(tmp_path: Path, command: str) -> None:
    """An immutable (chattr +i) output file is refused in one line before the work, root
    included: the rename that writes every output could not replace it."""
    suffix = {"mjcf": ".xml", "record": ".rrd", "evolve": ".rrd", "bench": ".json"}[command]
    target = tmp_path / f"locked{suffix}"
    target.write_text("keep\n")
    if not _chattr("+i", target):
        pytest.skip("chattr +i is not available here (needs root and a file system with inode flags)")
    ctl = tmp_path / "ctl.json"
    ctl.write_text(json.dumps({"kind": "table", "layout": "101000010000010", "table": [0, 1, 2, 3] * 4}))
    argv = {
        "mjcf": ["mjcf", "-o", str(target)],
        "record": ["record", str(ctl), "-o", str(target)],
        "evolve": [*SMOKE, "-o", str(tmp_path / "run"), "--record", str(target)],
        "bench": ["bench", "--quick", "--json", str(target)],
    }[command]
    try:
        rc, err = run_cli(["-q", *argv])
    finally:
        _chattr("-i", target)
    assert rc == 2 and "it is immutable (chattr)" in err and len(err.strip().splitlines()) == 1, err
    assert target.read_text() == "keep\n"
    assert not (tmp_path / "run").exists()


def _vulkan() -> bool:
    import glob

    dirs = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d")
    return any(glob.glob(f"{d}/*.json") for d in dirs) or bool(os.environ.get("VK_ICD_FILENAMES"))


RECORD = ["record", "{ctl}", "--arena", "box", "--steps", "20"]
CLIMB = ["evolve", "climb", "--budget", "smoke", "--backend", "serial"]
SYMLINKED_OUTPUTS = {
    "mjcf -o": (["mjcf", "-o", "{o}/l.xml"], "l.xml"),
    "record -o": ([*RECORD, "-o", "{o}/l.rrd"], "l.rrd"),
    "record --screenshot": (
        [*RECORD, "-o", "{o}/ok.rrd", "--screenshot", "{o}/l.png"],
        "l.png",
    ),
    "export-c -o": (["export-c", "--expr", "[0]", "-o", "{o}"], "mkalpha_controller.h"),
    "ga -o": (["ga", "--budget", "smoke", "-o", "{o}"], "convergence.png"),
    "ga --record": (["ga", "--budget", "smoke", "-o", "{o}/g", "--record", "{o}/l.rrd"], "l.rrd"),
    "online -o": (["online", "--minutes", "1", "-o", "{o}"], "result.json"),
    "evolve gp -o": ([*SMOKE, "-o", "{o}"], "history.csv"),
    "evolve gp --record": ([*SMOKE, "-o", "{o}/e", "--record", "{o}/l.rrd"], "l.rrd"),
    "evolve climb -o": ([*CLIMB, "-o", "{o}"], "climbs.csv"),
}


@pytest.mark.parametrize("option", sorted(SYMLINKED_OUTPUTS))
def test_no_output_is_written_through_a_symlink(tmp_path: Path, option: str) -> None:
    """An output whose final path is a symlink to a file outside (`ln -s ../outside/precious
    o/NAME`) is replaced by the new file; the file it pointed to is never written
    (docs/hardening.md, "Outputs"). One case per option that writes."""
    argv, name = SYMLINKED_OUTPUTS[option]
    if "--screenshot" in argv and not (sys.platform.startswith("linux") and _vulkan()):
        pytest.skip("no Vulkan driver for the headless rerun viewer")
    (tmp_path / "outside").mkdir()
    precious = tmp_path / "outside" / "precious.txt"
    precious.write_text("precious\n")
    o = tmp_path / "o"
    o.mkdir()
    (o / name).symlink_to("../outside/precious.txt")
    ctl = tmp_path / "ctl.json"
    ctl.write_text(json.dumps({"kind": "table", "layout": "101000010000010", "table": [0, 1, 2, 3] * 4}))
    filled = [a.replace("{o}", str(o)).replace("{ctl}", str(ctl)) for a in argv]
    rc, err = run_cli(["-q", *filled])
    assert rc == 0, err
    assert precious.read_text() == "precious\n"
    assert not (o / name).is_symlink() and (o / name).is_file() and (o / name).stat().st_size > 0


# ----------------------------------------------------------- bounds where declared
BIG = "9" * 400
OUT_OF_BOUNDS = [
    (["gp"], "scene.robot.timestep_s=1e-300", "timestep_s must be in"),
    (["gp"], "scene.robot.mass_kg=1e300", "mass_kg must be in"),
    (["gp"], "task.step_m=1e300", "step_m must be in"),
    (["gp"], "task.area_weight=1e308", "area_weight must be in"),
    (["gp"], "scene.arena_seed=-1", "arena_seed must be an integer"),
    (["gp"], "scene.arena_seed=2147483648", "arena_seed must be an integer in 0..2147483647"),
    (["gp"], "scene.arena_seed=4294967296", "arena_seed must be an integer in 0..2147483647"),
    (["nn"], "nn.hidden=1025", "hidden must be an integer in 1..1024"),
    (["nn"], "nn.hidden=100000", "hidden must be an integer in 1..1024"),
    (["gp"], "validation_runs=1000000000", "validation_runs must be an integer in 1..10000"),
    (["gp"], "scene.arena_config.maze_rows=100001", "maze_rows must be an integer in 5..101"),
    (["gp"], "scene.arena_config.fixed_obstacles=1000000", "fixed_obstacles must be an integer in 0..1000"),
    (["gp"], "search=strong", "search strong means population 100"),
    (["climb"], "scene.arena_seed=-1", "arena_seed must be an integer"),
    (["codesign"], "scene.robot.timestep_s=1e-300", "timestep_s must be in"),
]


@pytest.mark.parametrize(("kind", "setting", "message"), OUT_OF_BOUNDS)
def test_settings_out_of_their_bounds_are_refused_before_any_file(
    tmp_path: Path, kind: list[str], setting: str, message: str
) -> None:
    """A setting outside the range it is declared with (physical ranges for timestep, mass,
    sizes and weights; counts; the maze seed labmaze takes; nn.hidden as controller files
    accept it; search=strong without the strong settings) is one line, exit 2, before the run
    directory exists (no config.json, no checkpoint)."""
    out = tmp_path / "run"
    argv = ["-q", "evolve", *kind, "--budget", "smoke", "--backend", "serial", "-o", str(out)]
    rc, err = run_cli([*argv, "--set", setting])
    assert rc == 2 and message in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()


def test_a_huge_toml_integer_is_one_line(tmp_path: Path) -> None:
    """`collision_penalty = <400 digits>` in a --config TOML file is one line, not a traceback."""
    toml = tmp_path / "big.toml"
    toml.write_text(f"[task]\ncollision_penalty = {BIG}\n")
    out = tmp_path / "run"
    rc, err = run_cli(["-q", *SMOKE, "-o", str(out), "--config", str(toml)])
    assert rc == 2 and "collision_penalty must be a finite number" in err, err
    assert len(err.strip().splitlines()) == 1 and not out.exists()


def test_mujoco_warnings_are_one_line_and_no_log_file(tmp_path: Path) -> None:
    """A simulation that makes MuJoCo warn (a huge velocity, stepped three times) prints one
    stderr line for the process and writes no MUJOCO_LOG.TXT in the working directory."""
    code = (
        "import mujoco\nimport mkalpha_mj.mjcf.scene_runtime\n"
        "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><freejoint/>"
        "<geom size=\"0.1\"/></body></worldbody></mujoco>')\n"
        "d = mujoco.MjData(m)\n"
        "for _ in range(3):\n    d.qvel[:] = 1e300\n    mujoco.mj_step(m, d)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=ENV, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mkalpha: MuJoCo warning: "), res.stderr
    assert list(tmp_path.iterdir()) == []


# -------------------------------------------------------------------- Ray backend
RAY_WORKER_LINE = "mkalpha: a Ray worker died; Ray retries its tasks (results unchanged)"
RAY_CONTROLLER = {
    "kind": "table",
    "layout": "101000010000010",
    "table": [0, 1, 2, 1, 2, 1, 2, 1, 3, 1, 2, 1, 2, 1, 2, 1],
    "provenance": {"seed": 0},
}
RAY_CXX_LOG = re.compile(r"^\[\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d+ [A-Z] \d+ \d+\] ")  # Ray's C++ log lines


def _ray_evaluate(tmp_path: Path, backend: str = "ray") -> list[str]:
    controller = tmp_path / "controller.json"
    controller.write_text(json.dumps(RAY_CONTROLLER))
    argv = [sys.executable, "-m", "mkalpha_mj.cli", "-q", "evaluate", str(controller), "--backend", backend]
    return [*argv, "--workers", "2", "--runs", "24", "--steps", "300", "--seed", "3", "--json"]


@contextlib.contextmanager
def _local_ray_run(tmp_path: Path) -> Iterator[tuple[subprocess.Popen[str], set[int]]]:
    """`mkalpha evaluate --backend ray` (a local Ray) once its tasks run: the process and
    its descendants then; whatever is left at the end is killed by pid."""
    env = {**ENV, "RAY_USAGE_STATS_ENABLED": "0"}
    proc = subprocess.Popen(
        _ray_evaluate(tmp_path), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    kids: set[int] = set()
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            kids = _descendants(proc.pid)
            if len(_ray_pids(kids, b"ray::run_chunk")) >= 1:
                break
            time.sleep(0.1)
        assert proc.poll() is None and _ray_pids(kids, b"ray::run_chunk"), "Ray's tasks never started"
        yield proc, kids
    finally:
        for pid in [proc.pid, *kids]:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
        proc.communicate()


def _ray_pids(pids: set[int], marker: bytes) -> list[int]:
    found = []
    for pid in pids:
        with contextlib.suppress(OSError):
            if marker in Path(f"/proc/{pid}/cmdline").read_bytes():
                found.append(pid)
    return found


def _listening_sockets(pids: set[int]) -> list[tuple[int, str]]:
    """(pid, address) of every listening TCP socket the processes hold, from /proc/net/tcp{,6}."""
    import ipaddress
    import socket

    addresses: dict[str, str] = {}
    for table, family in (("tcp", socket.AF_INET), ("tcp6", socket.AF_INET6)):
        with contextlib.suppress(OSError):
            for row in Path(f"/proc/net/{table}").read_text().splitlines()[1:]:
                fields = row.split()
                if fields[3] != "0A":  # LISTEN
                    continue
                raw = bytes.fromhex(fields[1].split(":")[0])
                packed = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))  # host-order words
                addr = ipaddress.ip_address(socket.inet_ntop(family, packed))
                mapped = getattr(addr, "ipv4_mapped", None)
                addresses[fields[9]] = str(mapped or addr)
    found = []
    for pid in pids:
        for fd in Path(f"/proc/{pid}/fd").glob("*"):
            with contextlib.suppress(OSError):
                target = os.readlink(fd)
                if target.startswith("socket:[") and target[8:-1] in addresses:
                    found.append((pid, addresses[target[8:-1]]))
    return found


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc")
def test_a_local_ray_listens_on_loopback_only(tmp_path: Path) -> None:
    """Every TCP socket a local Ray run listens on (gcs_server, raylet, agents, workers, the
    driver) is bound to 127.0.0.1, not to every interface (`*:PORT`)."""
    pytest.importorskip("ray")
    with _local_ray_run(tmp_path) as (proc, kids):
        time.sleep(1.0)  # the agents' servers start beside the first tasks
        sockets = _listening_sockets({proc.pid, *_descendants(proc.pid)})
        gcs = set(_ray_pids(kids, b"gcs_server"))  # while it runs: /proc forgets it once killed
    assert sockets, "found no listening socket of Ray"
    assert {pid for pid, _ in sockets} & gcs, "the GCS was not seen"
    wide = [(pid, addr) for pid, addr in sockets if not addr.startswith("127.")]
    assert not wide, f"listening beyond loopback (pid, address): {wide}"


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_a_killed_ray_worker_keeps_stdout_one_json_object(tmp_path: Path) -> None:
    """A Ray worker SIGKILLed mid-run is retried: exit 0, stdout is exactly the JSON, equal to
    the serial backend's (timing aside), and Ray's `(raylet) A worker died...` messages are
    not printed; stderr holds at most our one line about it."""
    pytest.importorskip("ray")
    with _local_ray_run(tmp_path) as (proc, kids):
        os.kill(_ray_pids(kids, b"ray::run_chunk")[0], signal.SIGKILL)
        out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert set(err.strip().splitlines()) <= {RAY_WORKER_LINE}, err
    ray_result = json.loads(out)
    serial = subprocess.run(
        _ray_evaluate(tmp_path, "serial"), env=ENV, capture_output=True, text=True, timeout=120, check=True
    )
    expected = json.loads(serial.stdout)
    ray_result.pop("timing", None)
    expected.pop("timing", None)
    assert ray_result == expected


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_a_killed_raylet_is_one_line(tmp_path: Path) -> None:
    """SIGKILL of the local raylet mid-run: exit 1, nothing on stdout, no traceback, one
    `mkalpha evaluate: error:` line; the only other stderr lines Ray's driver may print are
    its own C++ log lines (timestamped, written by Ray's core worker, not Python)."""
    pytest.importorskip("ray")
    with _local_ray_run(tmp_path) as (proc, kids):
        os.kill(_ray_pids(kids, b"raylet/raylet")[0], signal.SIGKILL)
        out, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    assert out == "" and "Traceback" not in err, err
    lines = err.strip().splitlines()
    ours = [ln for ln in lines if not RAY_CXX_LOG.match(ln)]
    assert len(ours) == 1 and ours[0].startswith("mkalpha evaluate: error: the Ray workers were lost"), err


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_no_ray_process_outlives_a_killed_cli(tmp_path: Path) -> None:
    """SIGKILL of `mkalpha evaluate --backend ray`: within 10 s no process of its local Ray
    is alive (gcs_server, raylet, the dashboard and runtime-env agents, workers, the reaper)."""
    pytest.importorskip("ray")
    with _local_ray_run(tmp_path) as (proc, kids):
        time.sleep(1.0)  # the agents are up
        kids |= _descendants(proc.pid)
        assert _ray_pids(kids, b"ray::DashboardAgent") or _ray_pids(kids, b"raylet/raylet")
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(_alive(k) for k in kids):
            time.sleep(0.2)
        left = {k: Path(f"/proc/{k}/comm").read_text().strip() for k in kids if _alive(k)}
    assert not left, f"outlived the CLI: {left}"
