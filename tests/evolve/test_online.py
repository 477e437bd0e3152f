"""On-line evolution, Nordin-Banzhaf style (paper §6, §7): one continuous dm-control life."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers.event_log import EventLog

from mkalpha_mj.cli import main as cli
from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.evolve.online.config import OnlineConfig
from mkalpha_mj.evolve.online.evolution import OnlineResult, run_online
from mkalpha_mj.evolve.online.life import MINUTE_COLUMNS, fixed_life, life_seed
from mkalpha_mj.sim.simulator import Simulator

CFG = OnlineConfig(minutes=1)
SEED = 0


@pytest.fixture(scope="module")
def life(tmp_path_factory: pytest.TempPathFactory) -> tuple[OnlineResult, Path]:
    """One minute of on-line evolution with its files."""
    out = tmp_path_factory.mktemp("online")
    return run_online(CFG, SEED, out), out


def test_the_life_is_deterministic_per_seed(life: tuple[OnlineResult, Path]) -> None:
    """The same seed gives the same trajectory, per-minute log and final population;
    another seed gives another life."""
    first, _ = life
    again = run_online(CFG, SEED)
    np.testing.assert_array_equal(first.metrics.trajectory, again.metrics.trajectory)
    pd.testing.assert_frame_equal(first.minutes, again.minutes)
    assert [m.to_json() for m in first.population] == [m.to_json() for m in again.population]
    other = run_online(CFG, SEED + 1)
    assert not np.array_equal(first.metrics.trajectory, other.metrics.trajectory)


def test_the_robot_is_never_reset_between_individuals(life: tuple[OnlineResult, Path]) -> None:
    """One reset for the whole life; the physics clock ran through every decision (a
    reset would restart it); slices follow one another every `slice_decisions`; and no
    decision moves the robot further than a motion primitive can (no jump back to a
    start pose at a slice boundary)."""
    res, _ = life
    per = CFG.scene.task.decision_period_s
    assert res.resets == 1
    assert res.sim_time_s >= CFG.decisions * per - 1e-6
    starts = res.slice_starts
    assert starts == list(range(0, CFG.decisions, CFG.slice_decisions))
    traj = res.metrics.trajectory
    assert traj.shape == (CFG.decisions + 1, 3)
    jumps = np.linalg.norm(np.diff(traj[:, :2], axis=0), axis=1)
    assert jumps.max() < 2 * CFG.scene.task.step_m
    assert jumps[np.array(starts[1:]) - 1].max() < 2 * CFG.scene.task.step_m
    assert res.tournaments == CFG.decisions // (CFG.slice_decisions * CFG.tournament_size)
    assert res.children == 2 * res.tournaments and len(res.population) == CFG.population


def test_collisions_per_minute_sum_to_the_episode_count(life: tuple[OnlineResult, Path]) -> None:
    """The per-minute collisions (counted by the on-line loop) add up to the dm-control
    task's own count of the episode, which is not zero here; the files say the same."""
    res, out = life
    frame = pd.read_csv(out / "collisions_per_minute.csv")
    assert list(frame.columns[: len(MINUTE_COLUMNS)]) == list(MINUTE_COLUMNS)
    assert list(frame["minute"]) == list(range(1, CFG.minutes + 1))
    total = res.metrics.collisions
    assert total > 0
    assert int(frame["collisions"].sum()) == total == len(res.metrics.collision_steps)
    assert json.loads((out / "result.json").read_text())["collisions"] == total
    assert int(frame["slices"].sum()) == len(res.slice_starts)


def test_files_name_the_seed_and_hold_the_best_as_a_gp_controller(life: tuple[OnlineResult, Path]) -> None:
    """config.json keeps the seed, the life seed and the whole config; the best is a
    valid gp controller file of the final population."""
    res, out = life
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["seed"] == SEED and cfg["life_seed"] == life_seed(SEED)
    assert cfg["config"]["population"] == CFG.population == cfg["config"]["gp"]["population_size"]
    ctl = load_controller(out / "best_controller.json")
    assert ctl.kind == "gp" and ctl.provenance["budget"] == "online"
    assert ctl.expr in [m.to_json()["expr"] for m in res.population]


def test_observers_get_the_minute_rows_and_the_best_with_its_episode(life: tuple[OnlineResult, Path]) -> None:
    """A life tells each observer: on_start (no rows), a status line per simulated minute (those
    the progress callback gets, after the minute-0 line that starts the bar), then one row per
    minute equal to collisions_per_minute.csv's,
    on_finish with the final best and a trace of its recorded episode, then close; the life
    is the one lived without observers."""
    res, _ = life
    log, lines = EventLog(), []
    observed = run_online(CFG, SEED, progress=lines.append, observers=[log])
    assert log.kinds() == ["start", *["generation"] * len(res.minutes), "finish", "close"]
    assert log.calls[0] == ("start", [])
    assert log.lines == lines
    assert len(lines) == CFG.minutes + 1 and lines[0].startswith("online: minute 0/1,")  # 0: the bar's start
    assert lines[1].startswith("online: minute 1/1,")
    assert log.rows() == res.minutes.to_dict(orient="records") == observed.minutes.to_dict(orient="records")
    best, episode = log.finish()
    assert best == observed.controller == res.controller and episode is not None
    trace = episode()
    assert tuple(trace.table) == tuple(best.table) and trace.layout == best.layout


@pytest.mark.parametrize("rule", ["onset", "blocked"])
def test_a_fixed_life_is_the_fast_engine_episode_of_the_life_seed(rule: str) -> None:
    """A fixed controller's life starts where the on-line life starts and equals the fast
    engine's episode of :func:`life_seed` (same start, noise and physics), and its minutes'
    collisions are the engine's under each collision rule (docs/collision-rule.md)."""
    table = [0, 1, 2, 1, 1, 1, 2, 1, 2, 2, 2, 1, 1, 1, 2, 3]
    cfg = replace(CFG, scene=replace(CFG.scene, task=replace(CFG.scene.task, collision_rule=rule)))
    fixed = fixed_life(table, cfg, SEED)
    sim = Simulator(cfg.scene)
    fast = sim.run(table, life_seed(SEED), full=True)
    np.testing.assert_array_equal(fixed.metrics.trajectory, fast.trajectory)
    assert fixed.metrics.collisions == fast.collisions == int(fixed.minutes["collisions"].sum())
    assert fixed.metrics.behaviour == fast.behaviour
    if rule == "blocked":
        assert fast.collisions == fast.behaviour[1]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--minutes", "0"], "--minutes: 0 is not an integer in 1..10000"),
        (["--population", "3"], "population 3 is smaller than a tournament of 4"),
        (["--arena", "moon"], "unknown arena 'moon'"),
        (["--slice", "0"], "--slice: 0 is not an integer in 1..10000"),
    ],
)
def test_impossible_settings_are_one_line_of_error(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`mkalpha online` refuses zero minutes, a population smaller than a tournament, an
    unknown arena and empty slices with exit status 2 and one stderr line, writing nothing."""
    assert cli(["online", *args, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not (tmp_path / "x").exists()


def test_odd_tournaments_are_refused() -> None:
    """A tournament cannot be split into a breeding and a replaced half unless it is even."""
    with pytest.raises(ValueError, match="even"):
        OnlineConfig(tournament_size=3)


def test_the_recorded_best_episode_runs_in_the_lifes_scene(life: tuple[OnlineResult, Path]) -> None:
    """``online --record``'s episode of the best takes the life's task, robot and arena settings
    (a ``--set`` override reaches it), with the best's layout and 600 decisions."""
    from dataclasses import replace

    from mkalpha_mj.evolve.online.evolution import RECORDED_DECISIONS, best_episode

    res, _ = life
    assert res.controller is not None
    plain = best_episode(res.controller, CFG, SEED)
    task = replace(CFG.scene.task, step_m=0.03, collision_penalty=20.0)
    other = replace(CFG, scene=replace(CFG.scene, task=task))
    moved = best_episode(res.controller, other, SEED)
    assert len(plain.sim_time) == len(moved.sim_time) == RECORDED_DECISIONS + 1
    assert moved.config.step_m == 0.03 and moved.config.collision_penalty == 20.0
    assert plain.config.step_m == CFG.scene.task.step_m and moved.layout == res.controller.layout
