"""The table hill climber (docs/decisions.md D12.1): monotone, a verified local optimum, exact budget."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path

import pytest

from mkalpha_mj.cli import main
from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.controllers.table import reactive_table
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evolve.climb.config import ClimbConfig
from mkalpha_mj.evolve.climb.search import hill_climb, neighbours
from mkalpha_mj.world.seeding import episode_seeds

CONFIG = ClimbConfig.preset("smoke", steps=30)
SCENE = CONFIG.scene
SEEDS = episode_seeds(0, "fitness", 0, CONFIG.runs)
HAND = reactive_table(SCENE.sensor_layout.angles_deg)
COMMITTED = (
    Path(__file__).resolve().parents[2]
    / "logs/gp_layout_vs_uniform/runs/quick/paper_ga/seed_0/best_controller.json"
)


class Counting(Evaluator):
    """A real serial evaluator that counts the tables it is asked to score."""

    tables_scored = 0

    def fitness(self, tables: Sequence[Sequence[int]], seeds: Sequence[int]):  # type: ignore[no-untyped-def]
        self.tables_scored += len(tables)
        return super().fitness(tables, seeds)


def _fresh_fitness(tables: Sequence[Sequence[int]]) -> list[float]:
    """Fitness from a new evaluator without cache: independent of the climb's bookkeeping."""
    with Evaluator(SCENE, backend="serial", cache=False) as ev:
        return [f for f, _ in ev.fitness(tables, SEEDS)]


def test_neighbours_are_every_one_entry_change() -> None:
    """A 16-entry table has 48 neighbours, each differing from it in exactly one entry."""
    moves = neighbours(HAND)
    assert len(moves) == len(set(moves)) == 48
    assert all(HAND[i] != c for i, c in moves)


def test_climb_reaches_a_local_optimum_no_neighbour_beats() -> None:
    """From the hand rule, without random restarts and with budget to spare, the climb stops at
    a table it flags as a local optimum; scoring all 48 one-entry changes from scratch finds none
    better, and the table's own fitness is the reported one, at least the start's."""
    with Evaluator(SCENE, backend="serial") as ev:
        result = hill_climb(ev, SEEDS, [("hand", HAND)], 5000, 0, random_starts=False)
    assert result.local_optimum and result.evaluations < 5000
    assert len(result.climbs) == 1 and result.climbs[0].local_optimum
    best, *around = _fresh_fitness(
        [result.table] + [_with(result.table, i, c) for i, c in neighbours(result.table)]
    )
    assert best == result.fitness
    assert len(around) == 48 and max(around) <= best
    (start,) = _fresh_fitness([HAND])
    assert result.fitness >= start == result.climbs[0].start_fitness


def test_never_worse_than_any_start_and_history_is_monotone() -> None:
    """With several starts and random restarts, the best is at least every start's fitness, each
    climb ends no worse than it began, and the history of bests only rises."""
    starts = [("hand", HAND), ("forward", (0,) * 16), ("committed", load_controller(COMMITTED).table)]
    with Evaluator(SCENE, backend="serial") as ev:
        result = hill_climb(ev, SEEDS, starts, 800, 1)
    assert result.fitness >= max(_fresh_fitness([t for _, t in starts]))
    assert all(c.fitness >= c.start_fitness for c in result.climbs)
    assert [c.start for c in result.climbs[:3]] == ["hand", "forward", "committed"]
    fits = [r["best_fitness"] for r in result.history]
    assert fits == sorted(fits) and fits[-1] == result.fitness
    assert all(
        a["evaluations"] < b["evaluations"] for a, b in zip(result.history, result.history[1:], strict=False)
    )


@pytest.mark.parametrize("budget", [1, 47, 137])
def test_budget_is_spent_exactly(budget: int) -> None:
    """With random restarts the climber scores exactly `budget` tables (starts included), counted
    by the evaluator itself and by the climbs, cached or not."""
    with Counting(SCENE, backend="serial") as ev:
        result = hill_climb(ev, SEEDS, [("hand", HAND)], budget, 2, batch_size=7)
        assert ev.tables_scored == result.evaluations == budget
    assert sum(c.evaluations for c in result.climbs) == budget


def test_same_seed_same_result_and_backends_agree() -> None:
    """Same seed: the same climbs and history, serially and through a 2-worker process pool;
    another seed scans in another order."""
    runs = []
    for backend, seed in (("serial", 3), ("process", 3), ("serial", 4)):
        with Evaluator(SCENE, backend=backend, workers=2) as ev:
            runs.append(hill_climb(ev, SEEDS, [("hand", HAND)], 120, seed))
    a, b, c = runs
    assert (a.table, a.fitness, a.history, a.climbs) == (b.table, b.fitness, b.history, b.climbs)
    assert (a.history, a.climbs) != (c.history, c.climbs)


def test_cli_climb_writes_its_files(tmp_path: Path) -> None:
    """`mkalpha evolve climb` climbs from the hand rule and a committed GP best (in that order)
    and writes config.json, history.csv, climbs.csv and a table controller file; --resume of a
    finished climb rewrites the same files, and a new climb into its directory is refused."""
    out = tmp_path / "climb"
    args = [
        "-q",
        "evolve",
        "climb",
        "--budget",
        "smoke",
        "--evaluations",
        "400",
        "--no-random-starts",
        "--backend",
        "serial",
    ]
    assert main([*args, "--start", str(COMMITTED), "--seed", "5", "--out", str(out)]) == 0
    best = load_controller(out / "best_controller.json")
    assert best.kind == "table" and best.provenance["evaluations"] <= 400
    rows = list(csv.DictReader((out / "climbs.csv").open()))
    assert [r["start"] for r in rows[:2]] == ["hand_reactive", str(COMMITTED)]
    assert sum(int(r["evaluations"]) for r in rows) == best.provenance["evaluations"]
    assert json.loads((out / "config.json").read_text())["seed"] == 5
    history = list(csv.DictReader((out / "history.csv").open()))
    assert float(history[-1]["best_fitness"]) == best.provenance["fitness"]
    files = {n: (out / n).read_bytes() for n in ("history.csv", "climbs.csv", "best_controller.json")}
    assert main(["-q", "evolve", "climb", "--resume", str(out), "--backend", "serial"]) == 0  # already done
    assert files == {n: (out / n).read_bytes() for n in files}
    assert main([*args, "--out", str(out)]) == 2  # a new climb never overwrites one


def test_cli_climb_refuses_a_start_of_another_layout(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A start file made for another layout is a one-line error (exit 2), and nothing is climbed."""
    args = ["-q", "evolve", "climb", "--budget", "smoke", "--layout", "uniform", "--out", str(tmp_path / "x")]
    assert main([*args, "--start", str(COMMITTED)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "layout" in err
    assert not (tmp_path / "x").exists()


def _with(table: Sequence[int], entry: int, command: int) -> tuple[int, ...]:
    out = list(table)
    out[entry] = command
    return tuple(out)


def test_resumed_climb_ends_like_an_uninterrupted_one(tmp_path: Path) -> None:
    """A climb killed after its first checkpoint past 40 evaluations (mid-climb) and resumed
    returns the same best, history, climbs and cache counts as one that ran through; a
    checkpoint made under another budget is refused."""
    from mkalpha_mj.evaluate.cache import FitnessCache
    from mkalpha_mj.evolve.loop.files import CheckpointError

    def climb(ev: Evaluator, **kw: object):  # type: ignore[no-untyped-def]
        return hill_climb(ev, SEEDS, [("hand", HAND)], 150, 6, batch_size=4, checkpoint_every=20, **kw)  # type: ignore[arg-type]

    with Evaluator(SCENE, backend="serial", cache=FitnessCache()) as ev:
        full = climb(ev, checkpoint_dir=tmp_path / "full")

    class KilledError(Exception):
        pass

    class Dying(Evaluator):
        def fitness(self, tables, seeds):  # type: ignore[no-untyped-def]
            if self.timing.episodes_simulated + self.timing.episodes_cached >= 47 * len(seeds):
                raise KilledError
            return super().fitness(tables, seeds)

    with Dying(SCENE, backend="serial", cache=FitnessCache()) as ev, pytest.raises(KilledError):
        climb(ev, checkpoint_dir=tmp_path / "cut")
    saved = json.loads((tmp_path / "cut" / "checkpoint.json").read_text())
    assert 40 <= saved["state"]["used"] < 47 and saved["state"]["climb"] is not None
    with Evaluator(SCENE, backend="serial", cache=FitnessCache()) as ev:
        resumed = climb(ev, checkpoint_dir=tmp_path / "cut", resume=True)
    assert resumed == full
    with Evaluator(SCENE, backend="serial") as ev, pytest.raises(CheckpointError, match="another config"):
        hill_climb(
            ev, SEEDS, [("hand", HAND)], 151, 6, batch_size=4, checkpoint_dir=tmp_path / "cut", resume=True
        )


def test_a_directory_of_bests_gives_every_best_of_the_layout() -> None:
    """--start DIR climbs from every best_controller.json under DIR made for the climb's layout,
    sorted by path, after the hand rule; a directory with none for the layout is an error."""
    from mkalpha_mj.evolve.climb.run import start_tables

    runs = COMMITTED.parents[2]  # .../runs/quick: three layouts, five seeds each
    starts = start_tables("101000010000010", [runs])
    assert starts[0] == ("hand_reactive", HAND)
    labels = [label for label, _ in starts[1:]]
    assert labels == sorted(labels) and len(labels) == 5 and all("/paper_ga/" in x for x in labels)
    assert (str(COMMITTED), load_controller(COMMITTED).table) in starts
    with pytest.raises(ValueError, match=r"no best_controller\.json for layout"):
        start_tables("100000000000001", [runs], hand=False)


def test_planar_climb_through_the_cli_and_the_batch_backend(tmp_path: Path) -> None:
    """`evolve climb --fidelity planar` climbs in the planar fidelity: config.json says so, and
    the serial and batch backends end on the same table and fitness."""
    results = []
    for backend in ("serial", "batch"):
        out = tmp_path / backend
        argv = ["-q", "evolve", "climb", "--budget", "smoke", "--fidelity", "planar", "--evaluations", "60"]
        assert main([*argv, "--backend", backend, "--out", str(out)]) == 0
        saved = json.loads((out / "config.json").read_text())
        assert saved["config"]["scene"]["fidelity"] == "planar"
        best = load_controller(out / "best_controller.json")
        results.append((best.table, best.provenance.get("fitness")))
    assert results[0] == results[1]
    assert ClimbConfig.preset("smoke", fidelity="planar").scene.fidelity == "planar"
