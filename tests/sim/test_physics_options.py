"""Invariants of the wheeled physics options of docs/decisions.md D5.3: exact speed-ups change no
result; the optional ones keep the README's motion figures and step warning-free."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from mkalpha_mj.benchmarks import wheeled_profile
from mkalpha_mj.mjcf import builder as mjcf
from mkalpha_mj.sim.simulator import Simulator
from mkalpha_mj.world.arenas import build_arena
from mkalpha_mj.world.config import RobotConfig, Scene, TaskConfig
from mkalpha_mj.world.layout import parse_layout

_EXACT_BITS = int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE | mujoco.mjtDisableBit.mjDSBL_ISLAND)
TABLES = [(0,) * 16, (0, 1, 2, 3, 0, 2, 1, 3, 2, 2, 1, 1, 0, 3, 3, 0)]


@pytest.mark.parametrize("arena", ["maze", "box", "complex"])
def test_exact_speedups_give_bit_identical_episodes(arena: str) -> None:
    """Episodes with exact_speedups (no midphase; no islands when the model has one tree) have
    the same trajectory, metrics and final state as the model without them."""
    task = TaskConfig(decisions=80)
    fast = Simulator(Scene(arena=arena, task=task))
    plain = Simulator(Scene(arena=arena, task=task))
    assert fast.model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)
    plain.model.opt.disableflags &= ~_EXACT_BITS
    for table in TABLES:
        for seed in (0, 1):
            a, b = fast.run(table, seed, full=True), plain.run(table, seed, full=True)
            assert np.array_equal(a.trajectory, b.trajectory)
            assert (a.area_cells, a.collisions, a.consulted) == (b.area_cells, b.collisions, b.consulted)
            assert np.array_equal(fast.data.qpos, plain.data.qpos)
            assert np.array_equal(fast.data.qvel, plain.data.qvel)


def test_islands_stay_on_where_there_are_several_trees() -> None:
    """Island discovery is only switched off for a single kinematic tree (not in the complex
    arena, whose loose objects would then be solved differently)."""
    layout = parse_layout("101000010000010")
    island = int(mujoco.mjtDisableBit.mjDSBL_ISLAND)
    maze, _ = mjcf.build_model(layout, build_arena("maze", 0))
    complex_, _ = mjcf.build_model(layout, build_arena("complex", 0))
    assert maze.ntree == 1 and maze.opt.disableflags & island
    assert complex_.ntree > 1 and not complex_.opt.disableflags & island


def test_option_fields_reach_the_model_and_its_xml() -> None:
    """solver_warmstart=False and sleep=True set MuJoCo's flags in the compiled model and in
    the written scene (so the viewer runs the same physics); the defaults set neither."""
    layout, arena = parse_layout("101000010000010"), build_arena("box", 0)
    default_xml = mjcf.scene_spec(layout, arena).to_xml()
    assert "warmstart" not in default_xml and "sleep=" not in default_xml
    cfg = RobotConfig(solver_warmstart=False, sleep=True)
    model, _ = mjcf.build_model(layout, arena, cfg)
    assert model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_WARMSTART)
    assert model.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    reloaded = mujoco.MjModel.from_xml_string(mjcf.scene_spec(layout, arena, cfg).to_xml())
    assert reloaded.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_WARMSTART)
    assert reloaded.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_SLEEP)


@pytest.mark.parametrize("value", [0, 1, "yes", None])
def test_option_fields_refuse_non_booleans(value: object) -> None:
    """The option fields take true or false only, naming the field."""
    for name in ("solver_warmstart", "sleep"):
        with pytest.raises(ValueError, match=f"^{name} must be true or false, got "):
            RobotConfig(**{name: value})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "overrides", [{"solver_warmstart": False}, {"sleep": True}, {"solver_warmstart": False, "sleep": True}]
)
def test_options_keep_the_readme_motion_figures_warning_free(overrides: dict[str, bool]) -> None:
    """With each option the README's figures hold (the same harness as
    logs/bench_wheeled_profile.md): a step from rest 1.9-2.0 cm, a turn from rest within 0.3
    degrees, the middle 90% of 300 random steps within 1.81-2.03 cm and of turn errors
    within -0.85..+0.55 degrees, wall penetration no deeper than today's, no warning."""
    study = wheeled_profile
    today = study.accuracy(study.Variant("today", RobotConfig(), ""))
    acc = study.accuracy(study.Variant("option", replace(RobotConfig(), **overrides), ""))
    assert 1.9 <= acc["step_rest_cm"] <= 2.0
    assert acc["turn_rest_err_deg"] <= 0.3
    assert acc["step_p5_cm"] >= 1.81 and acc["step_p95_cm"] <= 2.03 + 1e-3
    assert acc["turn_p5_deg"] >= -0.85 and acc["turn_p95_deg"] <= 0.55
    assert acc["penetration_mm"] <= today["penetration_mm"] * 1.05
    assert acc["warnings"] == 0


@pytest.mark.parametrize("arena", ["maze", "box", "complex"])
def test_options_step_every_scene_warning_free(arena: str) -> None:
    """Episodes with both options on finish without a MuJoCo warning or a failed episode."""
    robot = RobotConfig(solver_warmstart=False, sleep=True)
    sim = Simulator(Scene(arena=arena, task=TaskConfig(decisions=120), robot=robot))
    for table in TABLES:
        result = sim.run(table, 3)
        assert not result.failed
        assert all(w.number == 0 for w in sim.data.warning)


@pytest.mark.parametrize(
    "argv", [["--rounds", "0"], ["--decisions", "-1"], ["--evals", "x"], ["--out", "/proc/x/p.md"]]
)
def test_wheeled_profile_bad_option_is_one_line(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    """A bad option of the wheeled-step profile is one line on stderr and exit status 2, before any
    measurement (a zero round count once ended in a StatisticsError traceback)."""
    assert wheeled_profile.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("wheeled_profile: error:"), err
