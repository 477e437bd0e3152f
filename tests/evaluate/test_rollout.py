"""The fast evaluation engine (docs/decisions.md D4): one semantics, exact cache, identical backends,
faults."""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mkalpha_mj import cli, tasks
from mkalpha_mj.controllers.files import Controller, save_controller
from mkalpha_mj.evaluate.cache import FitnessCache
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evaluate.rollout import evaluate
from mkalpha_mj.sim.behaviour import LABELS
from mkalpha_mj.sim.episode import DESCRIPTOR_COLUMNS, failed_fitness
from mkalpha_mj.sim.simulator import Simulator
from mkalpha_mj.world.config import RobotConfig, Scene, TaskConfig
from mkalpha_mj.world.seeding import episode_seed, episode_seeds

WANDER = (0, 1, 2, 1, 2, 1, 2, 1, 1, 1, 2, 1, 2, 1, 2, 1)
SHORT = TaskConfig(decisions=80)


@pytest.mark.parametrize("fidelity", ["wheeled", "planar"])
@pytest.mark.parametrize("arena", ["maze", "box", "complex"])
def test_fast_path_equals_the_dm_control_task(arena: str, fidelity: str) -> None:
    """Same seed and controller through env.step and through the engine, in each fidelity:
    identical metrics, trajectory, commands, percepts and collision steps (noise on, moving
    obstacles on)."""
    config = TaskConfig(decisions=150)
    scene = Scene(arena=arena, task=config, fidelity=fidelity)
    env = tasks.explore(scene, 9)
    sim = Simulator(scene)
    for episode in range(2):
        slow = tasks.run_table(env, WANDER)
        fast = sim.run(WANDER, episode_seed(9, "task", episode), full=True)
        assert slow.row() == fast.row()
        np.testing.assert_array_equal(slow.trajectory, fast.trajectory)
        np.testing.assert_array_equal(slow.commands, fast.commands)
        np.testing.assert_array_equal(slow.percepts, fast.percepts)
        assert slow.collision_steps == fast.collision_steps
        np.testing.assert_array_equal(slow.in_contact, fast.in_contact)
        assert slow.consulted == fast.consulted


PUSH = (0,) * 16  # forward whatever it sees: it pushes into the first wall it meets


@pytest.mark.parametrize("fidelity", ["wheeled", "planar"])
@pytest.mark.parametrize("rule", ["onset", "blocked"])
def test_both_collision_rules_count_identically_in_every_engine(rule: str, fidelity: str) -> None:
    """Invariant (docs/collision-rule.md): under each rule the dm-control task and the fast
    engine give the same metrics, behaviour counts and counted decisions, and the serial,
    process, batch and (wheeled) Ray backends byte-identical frames, descriptors included."""
    scene = Scene(task=TaskConfig(decisions=120, collision_rule=rule), fidelity=fidelity)
    env = tasks.explore(scene, 9)
    sim = Simulator(scene)
    for episode, table in enumerate((PUSH, WANDER)):
        slow = tasks.run_table(env, table)
        fast = sim.run(table, episode_seed(9, "task", episode), full=True)
        assert slow.row() == fast.row() and slow.behaviour == fast.behaviour
        assert slow.collision_steps == fast.collision_steps
        np.testing.assert_array_equal(slow.in_contact, fast.in_contact)
        if episode == 0:
            assert fast.behaviour[1] > 5, "the pushing table must be blocked at a wall"
    tables = [PUSH, WANDER, *_tables(3, seed=7)]
    base = evaluate(tables, scene, 2, "serial", seed=6)
    blocked = (base["blocked_share"] * base["decisions"]).round().astype(int)
    if rule == "blocked":
        assert (base["collisions"] == blocked).all() and blocked.max() > 5
    else:  # the pushing table: few onsets, many blocked moves
        push = base["controller"] == 0
        assert base.loc[push, "collisions"].max() <= 3 < blocked[push].min()
    runs = [("process", 2), ("batch", 2)]
    if fidelity == "wheeled" and importlib.util.find_spec("ray") is not None:
        runs.append(("ray", 2))
    for backend, workers in runs:
        frame = evaluate(tables, scene, 2, backend, seed=6, workers=workers)
        assert frame.to_csv().encode() == base.to_csv().encode(), backend


def _tables(n: int, seed: int = 0) -> list[tuple[int, ...]]:
    rng = np.random.default_rng(seed)
    return [tuple(int(c) for c in rng.integers(0, 4, size=16)) for _ in range(n)]


@pytest.mark.parametrize("fidelity", ["wheeled", "planar"])
def test_batch_backend_gives_the_serial_frames(fidelity: str) -> None:
    """batch (mujoco.batch, 1 and 2 threads, every arena, noise and movers on) and serial:
    byte-identical frames, in each fidelity."""
    tables = [*_tables(5, seed=2), WANDER]
    for arena in ("maze", "box", "complex"):
        scene = Scene(arena=arena, fidelity=fidelity).with_decisions(60)
        base = evaluate(tables, scene, 3, "serial", seed=5).to_csv().encode()
        for workers in (1, 2):
            frame = evaluate(tables, scene, 3, "batch", seed=5, workers=workers)
            assert frame.to_csv().encode() == base, (arena, workers)
            assert frame.attrs["timing"]["backend"] == "batch"


def test_backends_and_worker_counts_give_identical_frames() -> None:
    """serial, process with 1 and 2 workers, batch, and ray: byte-identical results (timing aside)."""
    tables = [*_tables(4), WANDER]
    scene = Scene().with_decisions(60)
    frames = [evaluate(tables, scene, 3, "serial", seed=4)]
    frames.append(evaluate(tables, scene, 3, "process", seed=4, workers=1))
    frames.append(evaluate(tables, scene, 3, "process", seed=4, workers=2))
    frames.append(evaluate(tables, scene, 3, "batch", seed=4, workers=2))
    pytest.importorskip("ray")
    frames.append(evaluate(tables, scene, 3, "ray", seed=4, workers=2))
    base = frames[0].to_csv().encode()
    for frame in frames[1:]:
        assert frame.to_csv().encode() == base
    assert frames[2].attrs["timing"]["workers"] == 2


def test_the_cache_is_exact_and_generalises_over_unconsulted_entries() -> None:
    """Cached results equal simulated ones; a table that differs only where the episode never
    looked is served from the cache; one that differs where it looked is simulated."""
    scene = Scene(task=SHORT)
    seeds = episode_seeds(0, "fitness", 0, 3)
    with Evaluator(scene, backend="serial") as ev, Evaluator(scene, backend="serial", cache=False) as raw:
        first = ev.episodes([WANDER], seeds)[0]
        consulted = set().union(*(r.consulted for r in first))
        unseen = [p for p in range(16) if p not in consulted]
        assert unseen, "the test needs a percept the episodes never met"
        twin = list(WANDER)
        twin[unseen[0]] = (twin[unseen[0]] + 1) % 4
        other = list(WANDER)
        seen = min(consulted)
        other[seen] = (other[seen] + 2) % 4
        hits_before = ev.cache.hits if ev.cache else 0
        again = ev.episodes([tuple(twin)], seeds)[0]
        assert ev.cache is not None and ev.cache.hits - hits_before == len(seeds)
        assert again == first
        assert ev.episodes([tuple(other)], seeds)[0] == raw.episodes([tuple(other)], seeds)[0]
        assert raw.episodes([tuple(twin)], seeds)[0] == first


def test_cache_journal_replays_to_the_same_cache(tmp_path: Path) -> None:
    """A cache rebuilt from its journal serves exactly the same results."""
    scene = Scene(task=SHORT)
    seeds = episode_seeds(1, "fitness", 0, 2)
    cache = FitnessCache()
    cache.attach_journal(tmp_path / "c.jsonl")
    with Evaluator(scene, backend="serial", cache=cache) as ev:
        want = ev.episodes(_tables(5, 3), seeds)
    n = cache.journal_lines()
    cache.close()
    fresh = FitnessCache()
    fresh.attach_journal(tmp_path / "c.jsonl", keep_lines=n)
    for table, row in zip(_tables(5, 3), want, strict=True):
        assert [fresh.get(scene.key, s, table) for s in seeds] == row
    fresh.close()


def test_journals_before_the_behaviour_counts_read_back_and_rules_never_mix(tmp_path: Path) -> None:
    """A five-element journal line (written before the behaviour counts) reads back as the same
    scalar result with no counts (its descriptors NaN); a cache holding a scene's results under
    one collision rule serves nothing to the same scene under the other (the scene key differs)."""
    scene = Scene(task=SHORT)
    seeds = episode_seeds(1, "fitness", 0, 2)
    cache = FitnessCache()
    cache.attach_journal(tmp_path / "c.jsonl")
    with Evaluator(scene, backend="serial", cache=cache) as ev:
        want = ev.episodes([WANDER], seeds)[0]
    n = cache.journal_lines()
    cache.close()
    old = [json.dumps(json.loads(line)[:5]) for line in (tmp_path / "c.jsonl").read_text().splitlines()]
    (tmp_path / "old.jsonl").write_text("\n".join(old) + "\n")
    fresh = FitnessCache()
    fresh.attach_journal(tmp_path / "old.jsonl", keep_lines=n)
    for s, res in zip(seeds, want, strict=True):
        got = fresh.get(scene.key, s, WANDER)
        assert got is not None and got.behaviour == () and res.behaviour != ()
        assert {k: v for k, v in got.row().items() if k in res.row() and v == v} == {
            k: v for k, v in res.row().items() if k not in DESCRIPTOR_COLUMNS
        }
    fresh.close()
    blocked = Scene(task=TaskConfig(decisions=80, collision_rule="blocked"))
    assert blocked.key != scene.key
    with Evaluator(blocked, backend="serial", cache=cache) as ev:
        ev.episodes([WANDER], seeds)
        assert ev.timing.episodes_cached == 0


def test_a_killed_worker_is_replaced_and_nothing_is_lost() -> None:
    """SIGKILL a worker mid-evaluation: the pool is replaced, its chunks redone, and the results
    equal a serial run exactly (no loss, no double counting)."""
    tables = _tables(6, 7)
    seeds = episode_seeds(2, "fitness", 0, 2)
    scene = Scene(task=TaskConfig(decisions=120))
    with Evaluator(scene, backend="serial") as ser:
        want = ser.fitness(tables, seeds)
    with Evaluator(scene, backend="process", workers=2, chunk=1) as ev:
        ev.fitness(tables[:1], seeds)  # start the workers

        def kill_one(pool: object) -> None:
            pid = next(iter(pool._processes))  # type: ignore[attr-defined]
            os.kill(pid, signal.SIGKILL)

        ev.kill_hook = kill_one
        got = ev.fitness(tables, seeds)
        assert ev.timing.worker_restarts >= 1
    assert got == want


def test_a_physics_blow_up_is_caught_and_scored_worst() -> None:
    """An unstable robot (a servo far too stiff for the timestep) diverges: the episode is marked
    failed and scored the documented worst fitness, not averaged in."""
    unstable = RobotConfig(motor_kp=500.0, motor_kv=0.0001, motor_timeconst_s=0.0)
    frame = evaluate([(0,) * 16], Scene(robot=unstable).with_decisions(40), 2, "serial")
    assert frame["failed"].all()
    assert (frame["fitness"] == failed_fitness(TaskConfig(decisions=40))).all()


@pytest.mark.parametrize("rule", ["onset", "blocked"])
@pytest.mark.parametrize("fidelity", ["wheeled", "planar"])
def test_evaluate_json_is_backend_independent(tmp_path: Path, fidelity: str, rule: str) -> None:
    """`mkalpha evaluate --json` prints the same bytes for serial, process and batch, timing
    aside, in each fidelity and under each collision rule (and says which fidelity and rule
    it ran; the behaviour descriptors and label included)."""
    path = save_controller(Controller.from_table(WANDER, "101000010000010"), tmp_path / "c.json")
    outs = []
    for backend in ("serial", "process", "batch"):
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "mkalpha_mj.cli",
                "evaluate",
                str(path),
                "--runs",
                "2",
                "--steps",
                "50",
                "--backend",
                backend,
                "--json",
                "--seed",
                "3",
                "--fidelity",
                fidelity,
                "--collision-rule",
                rule,
            ],
            capture_output=True,
            text=True,
            check=False,
        )
        assert proc.returncode == 0, proc.stderr
        data = json.loads(proc.stdout)
        assert data["timing"]["backend"] == backend
        data.pop("timing")
        outs.append(json.dumps(data, sort_keys=True))
    assert outs[0] == outs[1] == outs[2]
    first = json.loads(outs[0])
    assert len(first["runs"]) == 2 and first["scene"]["steps"] == 50
    assert first["scene"]["fidelity"] == fidelity and first["scene"]["collision_rule"] == rule
    assert first["behaviour"] in LABELS and 0.0 <= first["mean"]["contact_share"] <= 1.0
    assert all(set(DESCRIPTOR_COLUMNS) <= set(r) for r in first["runs"])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"backend": "gpu"}, "unknown backend"),
        ({"episodes": 0}, "episodes must be an integer of at least 1, got 0"),
        ({"arena": "kitchen"}, "unknown arena"),
        ({"steps": 0}, "decisions must be an integer of at least 1, got 0"),
    ],
)
def test_bad_evaluation_options(kwargs: dict, match: str) -> None:
    """Unknown backends, impossible episode counts, arenas and episode lengths are one-line errors."""
    given = {"arena": "maze", "steps": 10, "episodes": 1, "backend": "serial", **kwargs}
    with pytest.raises(ValueError, match=match):
        scene = Scene(arena=given["arena"]).with_decisions(given["steps"])
        evaluate([WANDER], scene, given["episodes"], given["backend"])


def test_bad_tables_are_refused() -> None:
    """A table of the wrong length or with a command outside 0..3 is refused by name."""
    with pytest.raises(ValueError, match="15 entries, expected 16"):
        evaluate([WANDER[:15]], Scene().with_decisions(10), 1, "serial")
    with pytest.raises(ValueError, match="entry 3"):
        evaluate([(0, 0, 0, 7) + (0,) * 12], Scene().with_decisions(10), 1, "serial")


def test_evaluate_cli_bad_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A missing or corrupt controller file: exit 2, one stderr line."""
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    for path in (tmp_path / "missing.json", bad):
        assert cli.main(["evaluate", str(path)]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1, err


class _PoisonScene(Scene):
    """A scene whose unpickling kills the worker process: every worker dies before any work."""

    def __reduce__(self):  # type: ignore[no-untyped-def]
        return (os._exit, (1,))


def test_workers_that_always_die_are_an_error_not_a_hang() -> None:
    """When every worker dies before finishing anything, the evaluator gives up with a clear
    error after a few pool replacements instead of retrying forever."""
    scene = _PoisonScene(task=SHORT)
    with Evaluator(scene, backend="process", workers=1, cache=False) as ev:
        with pytest.raises(RuntimeError, match="died 4 times in a row"):
            ev.fitness([WANDER], episode_seeds(0, "fitness", 0, 1))
        assert ev.timing.worker_restarts == 4
