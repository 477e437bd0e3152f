"""Rerun recordings (docs/decisions.md D14): real .rrd files written, verified and read back, real
screenshots.

Every file here is written by :mod:`mkalpha_mj.recording` and read back with
``rerun rrd verify`` and :class:`rerun.chunk.RrdReader`; the screenshot comes
from the headless rerun viewer (software Vulkan).
"""

from __future__ import annotations

import glob
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers.common import require
from rerun.chunk import RrdReader

from mkalpha_mj import cli, recording, tasks
from mkalpha_mj.controllers.files import Controller, save_controller
from mkalpha_mj.sim import trace
from mkalpha_mj.world.config import Scene, TaskConfig
from mkalpha_mj.world.seeding import episode_seed

LAYOUT = "101000010000010"
FORWARD = [0] * 16  # always forward: it runs into the walls of the box
MIXED = [0, 1, 1, 2, 0, 1, 2, 1, 0, 2, 1, 1, 3, 1, 2, 1]

# Measured with rerun-sdk 0.41.0: 600 decisions 0.26-0.37 MB, 6,000 decisions 1.8-2.9 MB over
# the three arenas; this test's 6,000-decision maze episode 2.5 MB. Quadratic growth (the whole
# trajectory re-logged every step) would be about 200 MB.
LONG_STEPS = 6000
LONG_MAX_BYTES = 4_000_000


# ----------------------------------------------------------------- helpers
def _rows(path: Path, entity: str, *, static: bool | None = False) -> list[dict[str, Any]]:
    """All rows logged on ``entity`` (temporal by default), each a dict of column -> value,
    sorted by ``step`` when the rows have one."""
    rows: list[dict[str, Any]] = []
    for chunk in RrdReader(path).stream():
        if chunk.entity_path != entity or (static is not None and chunk.is_static != static):
            continue
        batch = chunk.to_record_batch()
        columns = {name: batch.column(name).to_pylist() for name in batch.schema.names}
        for i in range(batch.num_rows):
            rows.append({name: values[i] for name, values in columns.items()})
    if any(r.get("step") is not None for r in rows):
        rows.sort(key=lambda r: (r.get("step") is None, r.get("step") or 0))
    return rows


def _yaw_of_xyzw(q: list[float]) -> float:
    x, y, z, w = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _one_line_error(capsys: pytest.CaptureFixture[str], command: str) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"mkalpha {command}: error: "), err
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture(scope="module")
def box_trace() -> trace.EpisodeTrace:
    tr = trace.trace_recorded_episode(FORWARD, Scene(LAYOUT, "box"), 0)
    assert tr.metrics.collisions >= 2, "the fixture must really collide"
    return tr


@pytest.fixture(scope="module")
def box_rrd(box_trace: trace.EpisodeTrace, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return recording.write_episode(box_trace, tmp_path_factory.mktemp("rec") / "box.rrd")


@pytest.fixture(scope="module")
def maze_trace() -> trace.EpisodeTrace:
    return trace.trace_recorded_episode(MIXED, Scene(LAYOUT, "maze"), 3)


@pytest.fixture(scope="module")
def maze_rrd(maze_trace: trace.EpisodeTrace, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return recording.write_episode(maze_trace, tmp_path_factory.mktemp("rec") / "maze.rrd")


@pytest.fixture(scope="module")
def controller_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("ctl") / "forward.json"
    return save_controller(Controller.from_table(FORWARD, LAYOUT), path)


# -------------------------------------------------------------------- trace
def test_trace_is_the_episode_the_task_runs() -> None:
    """Tracing does not perturb the episode: the same env seed under the same table gives
    the same trajectory and collisions through tasks.run_table as through the trace."""
    tr = trace.trace_recorded_episode(FORWARD, Scene(LAYOUT, "box").with_decisions(200), 0)
    env = tasks.explore(Scene(LAYOUT, "box", task=TaskConfig(decisions=200)), episode_seed(0, "record", 0))
    m = tasks.run_table(env, FORWARD)
    np.testing.assert_array_equal(tr.pose, m.trajectory)
    assert tr.metrics.collisions == m.collisions
    assert tr.collision_steps == m.collision_steps
    assert tr.area_cells[-1] == m.area_cells


def test_trace_running_metrics_are_monotone_and_end_at_the_metrics(
    box_trace: trace.EpisodeTrace,
) -> None:
    """Area, collisions, critical decisions and encountered cases so far never decrease, start
    at 0 and end at the episode's §4 metrics; collisions step up exactly after each onset."""
    tr, m = box_trace, box_trace.metrics
    for values, final in (
        (tr.area_cells, m.area_cells),
        (tr.collisions, m.collisions),
        (tr.critical_decisions, m.critical_decisions),
        (tr.encountered_cases, m.encountered_cases),
    ):
        assert values[0] == 0 and values[-1] == final
        assert np.all(np.diff(values) >= 0)
    assert [t - 1 for t in np.flatnonzero(np.diff(tr.collisions)) + 1] == list(m.collision_steps)
    np.testing.assert_allclose(tr.sim_time, tr.steps * tr.config.decision_period_s, atol=1e-9)


def test_trace_rejects_a_bad_table() -> None:
    """A table of the wrong length or with a command outside 0..3 is a ValueError."""
    with pytest.raises(ValueError, match="16 entries"):
        trace.trace_recorded_episode([0] * 8, Scene(LAYOUT, "box").with_decisions(5))
    with pytest.raises(ValueError, match=r"0\.\.3"):
        trace.trace_recorded_episode([4] * 16, Scene(LAYOUT, "box").with_decisions(5))


# ----------------------------------------------------------------- the file
def test_rrd_passes_rerun_verify(box_rrd: Path) -> None:
    """`rerun rrd verify` (the viewer binary itself, footers checked) accepts the file."""
    res = subprocess.run(
        [str(recording.viewer_binary()), "rrd", "verify", str(box_rrd)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert "1 file verified without error" in res.stdout + res.stderr


def test_robot_poses_equal_the_trajectory(box_rrd: Path, box_trace: trace.EpisodeTrace) -> None:
    """The robot's logged Transform3D at step t is the episode's pose t: x, y (float32) and the
    yaw of its quaternion equal metrics.trajectory; sim_time is t * decision period."""
    rows = _rows(box_rrd, "/world/robot")
    traj = box_trace.metrics.trajectory
    assert [r["step"] for r in rows] == list(range(len(traj)))
    xy = np.array([r["Transform3D:translation"][0][:2] for r in rows])
    yaw = np.array([_yaw_of_xyzw(r["Transform3D:quaternion"][0]) for r in rows])
    np.testing.assert_allclose(xy, traj[:, :2], atol=1e-6)
    np.testing.assert_allclose(np.angle(np.exp(1j * (yaw - traj[:, 2]))), 0.0, atol=1e-5)
    seconds = np.array([r["sim_time"].total_seconds() for r in rows])
    np.testing.assert_allclose(seconds, np.arange(len(traj)) * TaskConfig().decision_period_s, atol=1e-6)


def test_collision_markers_equal_the_collision_count(box_rrd: Path, box_trace: trace.EpisodeTrace) -> None:
    """Collision markers accumulate: an empty set at step 0, then one more at each onset
    (step = onset decision + 1), so the last set holds as many markers as the episode's
    collisions; the text log has one WARN line per collision."""
    m = box_trace.metrics
    rows = _rows(box_rrd, "/world/collisions")
    assert [r["step"] for r in rows] == [0, *(s + 1 for s in m.collision_steps)]
    counts = [len(r["Points3D:positions"] or []) for r in rows]
    assert counts == list(range(m.collisions + 1))
    assert counts[-1] == m.collisions > 0
    np.testing.assert_allclose(
        np.array(rows[-1]["Points3D:positions"]), box_trace.collision_points, atol=1e-6
    )
    events = _rows(box_rrd, "/log/events")
    assert sum(lvl == ["WARN"] for lvl in (r["TextLog:level"] for r in events)) == m.collisions


def test_blueprint_is_stored_in_the_file(box_rrd: Path) -> None:
    """The file holds a blueprint store with a 3D view, time-series views and a text-log
    view, and selects the `step` timeline."""
    reader = RrdReader(box_rrd)
    blueprints = reader.blueprints()
    assert len(blueprints) == 1
    classes: list[str] = []
    timelines: list[str] = []
    for chunk in reader.stream(store=blueprints[0]):
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            values = batch.column(name).to_pylist()
            if name == "ViewBlueprint:class_identifier":
                classes += [v[0] for v in values if v]
            if name == "TimePanelBlueprint:timeline":
                timelines += [v[0] for v in values if v]
    assert sorted(classes) == ["3D", "TextLog", "TimeSeries", "TimeSeries"]
    assert timelines == ["step"]


def test_scalars_and_rays_follow_the_trace(box_rrd: Path, box_trace: trace.EpisodeTrace) -> None:
    """Per-step scalars equal the trace (area, collisions, command); each step has one ray per
    sensor, red exactly where the percept bit the controller saw is 1."""
    tr = box_trace
    area = [r["Scalars:scalars"][0] for r in _rows(box_rrd, "/metrics/area_cells")]
    hits = [r["Scalars:scalars"][0] for r in _rows(box_rrd, "/metrics/collisions")]
    commands = [r["Scalars:scalars"][0] for r in _rows(box_rrd, "/decisions/command")]
    assert area == list(tr.area_cells) and area[-1] == tr.metrics.area_cells
    assert hits == list(tr.collisions)
    assert commands == list(tr.commands)
    rays = _rows(box_rrd, "/world/rays")
    assert len(rays) == tr.decisions + 1
    red = 0xE62828FF
    bits = tr.percept_bits()
    for t, row in enumerate(rays):
        assert len(row["Arrows3D:origins"]) == tr.layout.n_sensors
        assert [c == red for c in row["Arrows3D:colors"]] == list(bits[t])
    lengths = np.linalg.norm(np.array(rays[-1]["Arrows3D:vectors"]), axis=1)
    np.testing.assert_allclose(lengths, tr.ray_lengths()[-1], atol=1e-6)


def test_moving_obstacles_follow_the_physics(maze_rrd: Path, maze_trace: trace.EpisodeTrace) -> None:
    """A moving obstacle's logged transform at each step is its mocap position in the
    physics; a fixed one is logged once, statically, where the episode placed it."""
    obstacles = maze_trace.arena.obstacles
    moving = [i for i, o in enumerate(obstacles) if o.motion == "moving"]
    fixed = [i for i, o in enumerate(obstacles) if o.motion == "fixed"]
    assert moving and fixed
    for i in moving:
        path = f"/world/obstacles/{obstacles[i].name}"
        rows = _rows(maze_rrd, path)
        pos = np.array([r["Transform3D:translation"][0] for r in rows])
        np.testing.assert_allclose(pos, maze_trace.obstacle_position[:, i], atol=1e-6)
        assert np.ptp(pos[:, :2], axis=0).max() > 0.01, "it should move"
    for i in fixed:
        path = f"/world/obstacles/{obstacles[i].name}"
        assert _rows(maze_rrd, path) == []
        (row,) = _rows(maze_rrd, path, static=True)
        np.testing.assert_allclose(
            row["Transform3D:translation"][0], maze_trace.obstacle_position[0, i], atol=1e-6
        )


def test_trajectory_is_logged_every_k_steps(maze_rrd: Path, maze_trace: trace.EpisodeTrace) -> None:
    """The trajectory so far is re-logged only every k = trajectory_every(D) steps and at the
    end; the last strip is the whole trajectory."""
    d = maze_trace.decisions
    k = recording.trajectory_every(d)
    rows = _rows(maze_rrd, "/world/trajectory")
    assert [r["step"] for r in rows] == sorted({*range(k, d + 1, k), d})
    strip = np.array(rows[-1]["LineStrips3D:strips"][0])
    np.testing.assert_allclose(strip[:, :2], maze_trace.pose[:, :2], atol=1e-6)


def test_long_recording_stays_small(tmp_path: Path, maze_rrd: Path, maze_trace: trace.EpisodeTrace) -> None:
    """A 6,000-decision recording stays under 4 MB (measured 2.5 MB with rerun 0.41) and
    grows at most linearly: ten times the steps, under twelve times the 600-step file."""
    long = trace.trace_recorded_episode(MIXED, Scene(LAYOUT, "maze").with_decisions(LONG_STEPS), 3)
    path = recording.write_episode(long, tmp_path / "long.rrd")
    size, short = path.stat().st_size, maze_rrd.stat().st_size
    assert maze_trace.decisions * 10 == LONG_STEPS
    assert size < LONG_MAX_BYTES, f"{size} bytes"
    assert size < 12 * short, f"{size} vs {short} bytes"
    recording.verify_rrd(path)


# ---------------------------------------------------------------- evolution
def test_evolution_recording(tmp_path: Path, maze_trace: trace.EpisodeTrace) -> None:
    """Generation rows land on evolution/<key> on the generation timeline of their own (not on
    step, which is the best episode's decisions);
    index columns, bools, text and NaN are not plotted; the best episode follows, with its
    final pose once more at the last generation; the file verifies."""
    path = tmp_path / "evo.rrd"
    best = [float(3 * g) for g in range(6)]
    with recording.EvolutionRecorder(path, name="test") as rec:
        for g, b in enumerate(best):
            row = {
                "evaluations": 50 * g,
                "best_fitness": b,
                "mean_fitness": g / 2,
                "flag": True,
                "text": "x",
                "nan": float("nan"),
            }
            assert rec.log_generation(row) == g
        rec.log_best_episode(maze_trace)
    recording.verify_rrd(path)
    rows = _rows(path, "/evolution/best_fitness")
    assert [r["Scalars:scalars"][0] for r in rows] == best
    assert [r["generation"] for r in rows] == list(range(6))
    assert all(r.get("step") is None for r in rows)
    paths = {c.entity_path for c in RrdReader(path).stream()}
    assert {"/evolution/best_fitness", "/evolution/mean_fitness"} <= paths
    assert not paths & {"/evolution/evaluations", "/evolution/flag", "/evolution/text", "/evolution/nan"}
    robot = _rows(path, "/world/robot")
    on_steps = [r for r in robot if r.get("step") is not None]
    at_end = [r for r in robot if r.get("generation") == 5]
    assert len(on_steps) == maze_trace.decisions + 1
    (final,) = at_end
    np.testing.assert_allclose(final["Transform3D:translation"][0][:2], maze_trace.pose[-1, :2], atol=1e-6)
    with pytest.raises(ValueError, match="closed"):
        rec.log_generation({"best_fitness": 1.0})


def _rrd_receiver(port: int, out: Path) -> Any:
    """The rerun binary as a gRPC server on 127.0.0.1:port that saves what it receives."""
    import subprocess

    return subprocess.Popen(
        [str(recording.viewer_binary()), "--bind", "127.0.0.1", "--port", str(port), "--save", str(out)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )


def _wait_listening(port: int, timeout_s: float = 30.0) -> None:
    import socket
    import time

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise AssertionError(f"nothing listens on 127.0.0.1:{port}")


def _stop(proc: Any) -> None:
    import os
    import signal

    os.killpg(proc.pid, signal.SIGINT)
    try:
        proc.wait(timeout=20)
    except Exception:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)


@pytest.mark.filterwarnings("ignore:RRD file has no footer")  # the receiver is stopped, not closed
def test_live_stream_reaches_a_running_viewer_while_the_file_is_written(
    tmp_path: Path, maze_trace: trace.EpisodeTrace
) -> None:
    """With live= (--connect), an evolution recording goes both to its file and to a gRPC
    server on 127.0.0.1: the server receives the generation rows as they are logged (before
    the recorder is closed), and the file holds everything, its blueprint included."""
    import time

    port = recording.viewer.free_port()
    received = tmp_path / "received.rrd"
    server = _rrd_receiver(port, received)
    try:
        _wait_listening(port)
        url = recording.live_url(str(port))
        assert url == f"rerun+http://127.0.0.1:{port}/proxy"
        path = tmp_path / "evo.rrd"
        rec = recording.EvolutionRecorder(path, name="live", live=url)
        for g in range(4):
            rec.log_generation({"generation": g, "best_fitness": float(g)})
        rec._rec.flush(timeout_sec=20.0)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not (received.exists() and received.stat().st_size > 0):
            time.sleep(0.2)
        assert received.exists() and received.stat().st_size > 0  # streamed before close
        rec.log_best_episode(maze_trace)
        rec.close()
    finally:
        _stop(server)
    recording.verify_rrd(path)
    rows = _rows(path, "/evolution/best_fitness")
    assert [r["generation"] for r in rows] == list(range(4))
    got = _rows(received, "/evolution/best_fitness")
    assert [r["Scalars:scalars"][0] for r in got] == [0.0, 1.0, 2.0, 3.0]
    assert any(c.entity_path == "/world/robot" for c in RrdReader(received).stream())


def test_live_url_accepts_a_port_or_a_url_and_refuses_both_options() -> None:
    """--connect takes a port or a rerun+http url (default port 9876's proxy); giving it
    and --spawn together, or a malformed url, is a ValueError."""
    assert recording.live_url() is None
    assert recording.live_url("rerun+http://127.0.0.1:9876/proxy") == recording.DEFAULT_LIVE_URL
    assert recording.live_url("rerun+http://10.0.0.2:9000") == "rerun+http://10.0.0.2:9000/proxy"
    with pytest.raises(ValueError, match="not both"):
        recording.live_url("9876", spawn=True)
    with pytest.raises(ValueError, match="--connect wants"):
        recording.live_url("http:/nowhere")


def test_evolution_generations_must_increase(tmp_path: Path) -> None:
    """A generation index that does not increase is a ValueError."""
    with recording.EvolutionRecorder(tmp_path / "evo.rrd") as rec:
        rec.log_generation({"generation": 3, "best_fitness": 1.0})
        with pytest.raises(ValueError, match="does not follow"):
            rec.log_generation({"generation": 3, "best_fitness": 2.0})


def test_a_run_recording_that_logged_nothing_leaves_no_file(tmp_path: Path) -> None:
    """A run's recording (the `--record` subscriber) is renamed into place when it holds a
    row; a run that stops before its first row leaves no file and no temporary one; the rows
    of a run whose rows name no generation (the GA's, the on-line run's) go to 0, 1, 2, ..."""
    empty = recording.RunRecording(tmp_path / "empty.rrd", name="x")
    empty.on_start([])
    empty.on_progress("a status line is not recorded")
    empty.close()
    assert list(tmp_path.iterdir()) == []
    run = recording.RunRecording(tmp_path / "run.rrd", name="x")
    run.on_start([])
    for value in (1.0, 2.0):
        run.on_generation({"best_fitness": value})
    run.on_finish(None, None)
    run.close()
    assert [p.name for p in tmp_path.iterdir()] == ["run.rrd"]
    rows = _rows(tmp_path / "run.rrd", "/evolution/best_fitness")
    assert [(r["generation"], r["Scalars:scalars"]) for r in rows] == [(0, [1.0]), (1, [2.0])]


def test_observers_close_every_subscriber_when_one_fails() -> None:
    """Observers.close closes each subscriber even after one fails, then raises the first failure."""
    from mkalpha_mj.evolve.loop.observers import Observers

    closed: list[str] = []

    class Failing:
        def __init__(self, name: str) -> None:
            self.name = name

        def on_start(self, history: object) -> None: ...
        def on_progress(self, text: str) -> None: ...
        def on_generation(self, row: object) -> None: ...
        def on_finish(self, best: object, best_episode: object) -> None: ...

        def close(self) -> None:
            closed.append(self.name)
            raise OSError(f"{self.name} failed")

    with pytest.raises(OSError, match="a failed"):
        Observers([Failing("a"), Failing("b")]).close()  # type: ignore[list-item]
    assert closed == ["a", "b"]


# --------------------------------------------------------------- screenshot
def _vulkan_driver() -> bool:
    dirs = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d")
    return any(glob.glob(f"{d}/*.json") for d in dirs) or bool(os.environ.get("VK_ICD_FILENAMES"))


def test_record_with_screenshot(
    tmp_path: Path, controller_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`mkalpha record --screenshot` writes a verified .rrd and a PNG shot by the headless
    viewer at the last step: no view reported an error, and the 3D view shows the light
    floor of the arena (a viewer that drew no data would leave it dark)."""
    require(
        sys.platform.startswith("linux") and _vulkan_driver(),
        "no Vulkan driver for the headless rerun viewer (Debian: apt install mesa-vulkan-drivers)",
    )
    from PIL import Image

    rrd, png = tmp_path / "run.rrd", tmp_path / "run.png"
    argv = ["record", str(controller_file), "--arena", "box", "-o", str(rrd)]
    assert cli.main([*argv, "--screenshot", str(png)]) == 0, capsys.readouterr().err
    assert capsys.readouterr().out.split() == [str(rrd), str(png.resolve())]
    recording.verify_rrd(rrd)
    result = recording.screenshot(rrd, tmp_path / "again.png")
    assert result.view_errors == ()
    assert result.time == 600 and result.timeline == "step"
    for shot in (png, result.path):
        image = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
        h, w, _ = image.shape
        assert (w, h) == (1280, 800)
        view3d = image[int(0.1 * h) : int(0.7 * h), : int(0.55 * w)].mean(axis=2)
        assert (view3d > 200).mean() > 0.05, "the arena floor is not in the picture"
        assert image.std() > 20


# ---------------------------------------------------------------- bad input
def test_record_missing_or_corrupt_controller(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A missing or corrupt controller file is one error line, exit 2, and no .rrd."""
    out = tmp_path / "x.rrd"
    assert cli.main(["record", str(tmp_path / "missing.json"), "-o", str(out)]) == 2
    assert "missing.json" in _one_line_error(capsys, "record")
    bad = tmp_path / "bad.json"
    bad.write_text('{"kind": "table", "layout": "101000010000010", "table": [0, 9]}')
    assert cli.main(["record", str(bad), "-o", str(out)]) == 2
    _one_line_error(capsys, "record")
    bad.write_text("not json")
    assert cli.main(["record", str(bad), "-o", str(out)]) == 2
    _one_line_error(capsys, "record")
    assert not out.exists()


def test_record_unwritable_output(
    tmp_path: Path, controller_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An output in a missing directory, under a regular file, a directory, or without
    the .rrd/.png suffix is one error line, exit 2, before any episode runs."""
    blocker = tmp_path / "file.txt"
    blocker.write_text("")
    for out in (tmp_path / "no" / "x.rrd", blocker / "x.rrd", tmp_path, tmp_path / "x.txt"):
        assert cli.main(["record", str(controller_file), "-o", str(out)]) == 2
        assert str(out) in _one_line_error(capsys, "record")
    argv = ["record", str(controller_file), "-o", str(tmp_path / "ok.rrd")]
    assert cli.main([*argv, "--screenshot", str(tmp_path / "no" / "x.png")]) == 2
    _one_line_error(capsys, "record")
    assert not (tmp_path / "ok.rrd").exists()


def test_view_rejects_missing_and_corrupt_rrd(
    tmp_path: Path, box_rrd: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`mkalpha view` checks the file before starting a viewer: a missing file, random bytes,
    a truncated recording and bytes flipped inside one are each one error line, exit 2."""
    data = box_rrd.read_bytes()
    random = tmp_path / "random.rrd"
    random.write_bytes(np.random.default_rng(0).bytes(4096))
    truncated = tmp_path / "truncated.rrd"
    truncated.write_bytes(data[: len(data) // 2])
    flipped = tmp_path / "flipped.rrd"
    middle = len(data) // 2
    flipped.write_bytes(
        data[:middle] + bytes(b ^ 0xFF for b in data[middle : middle + 64]) + data[middle + 64 :]
    )
    for path in (tmp_path / "missing.rrd", random, truncated, flipped):
        assert cli.main(["view", str(path)]) == 2
        assert str(path) in _one_line_error(capsys, "view")


def test_view_without_display_is_one_line(
    box_rrd: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """With no display, `mkalpha view` on a valid file says so in one line (exit 2) instead of
    starting a viewer that cannot open a window."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if not sys.platform.startswith("linux"):
        pytest.skip("the display check is for Linux")
    assert cli.main(["view", str(box_rrd)]) == 2
    assert "no display" in _one_line_error(capsys, "view")


def test_console_script_corrupt_rrd(tmp_path: Path) -> None:
    """The installed `mkalpha` script prints one error line (no traceback) and exits 2 on a
    corrupt .rrd passed to view."""
    script = Path(sys.executable).with_name("mkalpha")
    if not script.exists():
        pytest.skip(f"console script not installed next to {sys.executable}")
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(b"RRF2" + bytes(200))
    res = subprocess.run([str(script), "view", str(bad)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mkalpha view: error:"), res.stderr


def test_ga_and_online_record_their_curves(tmp_path: Path) -> None:
    """`mkalpha ga --record` logs every variant's curves; `mkalpha online --record` logs the
    per-minute curves and an episode of the final best; both files verify."""
    ga_rrd, online_rrd = tmp_path / "ga.rrd", tmp_path / "online.rrd"
    assert (
        cli.main(["-q", "ga", "--budget", "smoke", "-o", str(tmp_path / "ga"), "--record", str(ga_rrd)]) == 0
    )
    assert (
        cli.main(["-q", "online", "--minutes", "1", "-o", str(tmp_path / "on"), "--record", str(online_rrd)])
        == 0
    )
    rerun = str(Path(sys.executable).parent / "rerun")
    for path, needles in (
        (ga_rrd, ["evolution/literal_best_fitness", "evolution/fixed_count_mean_fitness"]),
        (online_rrd, ["evolution/collisions", "world/robot"]),
    ):
        recording.verify_rrd(path)
        text = subprocess.run(
            [rerun, "rrd", "print", str(path)], capture_output=True, text=True, check=False
        ).stdout
        for needle in needles:
            assert needle in text, (path.name, needle)
