"""Co-evolution of layout and controller (docs/decisions.md D13): repair, operators, runs, resume, CLI
errors."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mkalpha_mj import cli
from mkalpha_mj.controllers import gp
from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evolve.codesign.config import CodesignConfig
from mkalpha_mj.evolve.codesign.ops import (
    Design,
    heirs,
    layout_crossover,
    move_sensor,
    repair,
    repair_table,
    repair_tree,
)
from mkalpha_mj.evolve.codesign.problem import CodesignProblem
from mkalpha_mj.evolve.codesign.run import run_codesign
from mkalpha_mj.evolve.controllers.run import read_history

CLI = [sys.executable, "-m", "mkalpha_mj.cli", "-q", "evolve", "codesign"]
N_SLOTS = 15

layouts = st.lists(st.integers(0, N_SLOTS - 1), min_size=1, max_size=4, unique=True).map(
    lambda s: tuple(sorted(s))
)


def _command(table: tuple[int, ...], slots: tuple[int, ...], world: dict[int, int]) -> int:
    """What a table answers when the rim reads ``world`` (slot -> bit; absent = 0)."""
    return table[sum(world.get(s, 0) << k for k, s in enumerate(slots))]


@settings(max_examples=300, deadline=None)
@given(old=layouts, new=layouts, data=st.data())
def test_repair_keeps_the_meaning_of_kept_sensors(
    old: tuple[int, ...], new: tuple[int, ...], data: st.DataObject
) -> None:
    """Whenever only sensors on slots both layouts share see something, the repaired table
    answers what the old one answered: a kept sensor keeps its meaning whatever its new index."""
    table = tuple(data.draw(st.lists(st.integers(0, 3), min_size=1 << len(old), max_size=1 << len(old))))
    fixed = repair_table(table, old, new, N_SLOTS)
    assert len(fixed) == 1 << len(new)
    shared = sorted(set(old) & set(new))
    bits = data.draw(st.lists(st.integers(0, 1), min_size=len(shared), max_size=len(shared)))
    world = dict(zip(shared, bits, strict=True))
    assert _command(fixed, new, world) == _command(table, old, world)


@settings(max_examples=200, deadline=None)
@given(old=st.lists(st.integers(0, N_SLOTS - 1), min_size=4, max_size=4, unique=True), data=st.data())
def test_a_moved_sensor_keeps_its_role_and_moving_back_restores_the_table(
    old: list[int], data: st.DataObject
) -> None:
    """After a move, the moved sensor reads for the controller what the removed one did (the
    other sensors unchanged), and moving it back gives the original table exactly."""
    slots = tuple(sorted(old))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    moved = move_sensor(slots, rng, N_SLOTS)
    (gone,) = set(slots) - set(moved)
    (came,) = set(moved) - set(slots)
    table = tuple(data.draw(st.lists(st.integers(0, 3), min_size=16, max_size=16)))
    fixed = repair_table(table, slots, moved, N_SLOTS)
    for p in range(16):
        world = {s: p >> k & 1 for k, s in enumerate(slots)}
        moved_world = {**world, came: world[gone]}
        assert _command(fixed, moved, moved_world) == _command(table, slots, world)
    assert repair_table(fixed, moved, slots, N_SLOTS) == table


@settings(max_examples=150, deadline=None)
@given(old=layouts, new=layouts, seed=st.integers(0, 2**32 - 1))
def test_repaired_tree_compiles_to_the_repaired_table(
    old: tuple[int, ...], new: tuple[int, ...], seed: int
) -> None:
    """A tree is repaired as its table is: [j] becomes its heir's index or the constant 0."""
    rng = np.random.default_rng(seed)
    tree = gp.random_tree(rng, gp.GPConfig(), len(old), bool(seed % 2))
    fixed = repair_tree(tree, old, new, N_SLOTS)
    assert fixed.n_function_nodes == tree.n_function_nodes
    assert gp.table(fixed, len(new)) == repair_table(gp.table(tree, len(old)), old, new, N_SLOTS)


def test_heirs_pair_nearest_first_and_leave_extras_unmatched() -> None:
    """Hand-built cases of the pairing rule: shared slots are the same sensor; the rest pair
    nearest first on the circular rim; a grown layout's extra sensor has no predecessor."""
    assert heirs((0, 2, 7, 13), (0, 2, 7, 13), N_SLOTS) == (0, 1, 2, 3)
    assert heirs((0, 2, 7, 13), (0, 7, 10, 13), N_SLOTS) == (0, 2, 1, 3)  # 2 moved to 10
    assert heirs((0, 7), (1, 14), N_SLOTS) == (0, 1)  # 1 takes 0 (1 slot, the lower new slot first)
    assert heirs((1,), (0, 14), N_SLOTS) == (0, None)  # 0 is 1 slot from 1, 14 is 2
    assert heirs((0, 5), (5,), N_SLOTS) == (1,)  # sensor 0 dropped: it reads 0
    assert repair_table((0, 1, 2, 3), (0, 5), (5,), N_SLOTS) == (0, 2)


def test_layout_crossover_respects_the_sensor_range() -> None:
    """1-point crossover children always have a count inside the range and distinct slots."""
    rng = np.random.default_rng(0)
    for _ in range(500):
        a = tuple(sorted(rng.choice(N_SLOTS, size=4, replace=False).tolist()))
        b = tuple(sorted(rng.choice(N_SLOTS, size=4, replace=False).tolist()))
        for lo, hi in ((4, 4), (1, 4), (2, 3)):
            child = layout_crossover(a, b, rng, N_SLOTS, lo, hi)
            assert lo <= len(child) <= hi and len(set(child)) == len(child) and list(child) == sorted(child)


def _config(**kw: object) -> CodesignConfig:
    return CodesignConfig.preset("smoke", **{"steps": 20, **kw})  # type: ignore[arg-type]


def test_breeding_gives_designs_whose_controller_fits_their_layout() -> None:
    """Every bred design, table or tree, sensor count fixed or ranged, has a controller for its
    own layout (its table has 2^N entries) and survives encode/decode unchanged."""
    for controller in ("table", "gp"):
        for lo in (4, 1):
            config = _config(controller=controller, min_sensors=lo, layout_mutation_prob=0.9)
            problem = CodesignProblem(
                config, Evaluator(config.design_scene((0, 1, 2, 3)), backend="serial"), (1,)
            )
            rng = np.random.default_rng(1)
            pop = [problem.random_individual(rng, i) for i in range(20)]
            fitness = np.arange(20, dtype=float)
            for i in range(200):
                child = problem.breed([pop[i % 20], pop[(7 * i + 3) % 20]], [1.0, 2.0], fitness, rng)
                assert lo <= child.n_sensors <= 4 and len(child.table()) == 1 << child.n_sensors
                assert problem.decode(problem.encode(child)) == child
                pop[i % 20] = child


def test_repair_leaves_an_unchanged_layout_alone() -> None:
    """Repairing to the design's own layout is the identity."""
    d = Design((0, 2, 7, 13), tuple(range(4)) * 4)
    assert repair(d, (0, 2, 7, 13), N_SLOTS) is d


def test_smoke_run_writes_files_that_evaluate_and_export_c_accept(tmp_path: Path) -> None:
    """A smoke run writes config.json, history.csv (one row per GE, with best_layout),
    best_controller.json for its best layout, and a checkpoint (that the same seed gives the same
    bytes is the resume test's); the controller file goes through `mkalpha evaluate` and
    `mkalpha export-c`."""
    a = run_codesign(_config(evaluations=100), 2, tmp_path / "a", backend="serial")
    rows = read_history(tmp_path / "a" / "history.csv")
    assert [int(r["evaluations"]) for r in rows] == [50, 100]
    best = load_controller(tmp_path / "a" / "best_controller.json")
    assert best.kind == "table" and best.layout.spec == rows[-1]["best_layout"]
    assert best.provenance["fitness"] == a.fitness and best.layout.n_sensors == 4
    assert (tmp_path / "a" / "checkpoint" / "checkpoint.json").is_file()
    meta = json.loads((tmp_path / "a" / "config.json").read_text())
    assert meta["kind"] == "codesign" and meta["seed"] == 2
    path = str(tmp_path / "a" / "best_controller.json")
    base = [sys.executable, "-m", "mkalpha_mj.cli", "-q"]
    ev = subprocess.run(
        [*base, "evaluate", path, "--runs", "1", "--steps", "10", "--backend", "serial", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert json.loads(ev.stdout)["controller"]["layout"] == best.layout.spec
    subprocess.run([*base, "export-c", path, "-o", str(tmp_path / "c")], check=True, capture_output=True)
    assert (tmp_path / "c" / "mkalpha_controller.h").is_file()


def test_gp_designs_with_a_sensor_range_run(tmp_path: Path) -> None:
    """Trees and a sensor-count range through the loop: the best is a gp controller file."""
    config = _config(evaluations=50, controller="gp", min_sensors=2, fidelity="planar")
    run_codesign(config, 0, tmp_path / "g", backend="serial")
    best = load_controller(tmp_path / "g" / "best_controller.json")
    assert best.kind == "gp" and 2 <= best.layout.n_sensors <= 4


def test_batch_backend_gives_the_serial_results(tmp_path: Path) -> None:
    """Designs of many layouts through the batch backend (its runner rebuilt for each layout)
    give the serial backend's history and best controller, byte for byte."""
    config = _config(evaluations=60, runs=1, steps=10, fidelity="planar")
    run_codesign(config, 4, tmp_path / "serial", backend="serial")
    run_codesign(config, 4, tmp_path / "batch", backend="batch", workers=2)
    for name in ("history.csv", "best_controller.json"):
        assert (tmp_path / "serial" / name).read_bytes() == (tmp_path / "batch" / name).read_bytes(), name


def _wait_for_checkpoint(path: Path, proc: subprocess.Popen[bytes], at_least: int) -> int:
    import time

    deadline = time.monotonic() + 300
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
    """A co-evolution killed with SIGKILL mid-way and resumed with --resume ends with
    byte-identical history.csv and best_controller.json to an uninterrupted run."""
    args = [
        "--budget",
        "smoke",
        "--evaluations",
        "100",
        "--seed",
        "5",
        "--backend",
        "serial",
        "--fidelity",
        "planar",
    ]
    full = tmp_path / "full"
    subprocess.run([*CLI, *args, "--out", str(full)], check=True, capture_output=True)
    cut = tmp_path / "cut"
    proc = subprocess.Popen(
        [*CLI, *args, "--out", str(cut)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    done = _wait_for_checkpoint(cut / "checkpoint" / "checkpoint.json", proc, 50)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert done < 100
    assert not (cut / "best_controller.json").exists()
    resumed = subprocess.run(
        [*CLI, "--resume", str(cut), "--backend", "serial"], capture_output=True, text=True, check=False
    )
    assert resumed.returncode == 0, resumed.stderr
    for name in ("history.csv", "best_controller.json"):
        assert (cut / name).read_bytes() == (full / name).read_bytes(), name


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--sensors", "0-5"], "within 1..8"),
        (["--sensors", "9"], "within 1..8"),
        (["--sensors", "2-6"], r"2..6 must lie within 1..4 (robot.sensors=4)"),
        (["--sensors", "two"], "count N or a range"),
        (["--controller", "nn"], "invalid choice"),
        (["--budget", "smoke", "--evaluations", "10"], "smaller than the population"),
        (["--resume", "/nonexistent/run"], "config.json is missing"),
        (["--budget", "smoke", "--backend", "gpu"], "unknown backend"),
        (["--layout", "101000010000010"], "not an option of evolve codesign"),
    ],
)
def test_bad_codesign_options_are_one_line(
    args: list[str], match: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Impossible sensor ranges, controllers, budgets, resumes and backends: exit 2, one stderr line."""
    assert cli.main(["-q", "evolve", "codesign", *args, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and match in lines[0], err
    assert not (tmp_path / "x" / "config.json").exists()


def test_resume_refuses_a_conflicting_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--resume with a run option that differs from the saved run's is one line, and changes nothing."""
    out = tmp_path / "r"
    run_codesign(_config(evaluations=50), 0, out, backend="serial")
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    capsys.readouterr()
    assert cli.main(["-q", "evolve", "codesign", "--resume", str(out), "--controller", "gp"]) == 2
    err = capsys.readouterr().err
    assert "conflicts with the saved run's" in err and len(err.strip().splitlines()) == 1, err
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
