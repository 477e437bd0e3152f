"""The planar fidelity (docs/decisions.md D5): its model, its motion against the wheeled model's, bad
input."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from mkalpha_mj import cli
from mkalpha_mj.mjcf.builder import build_model
from mkalpha_mj.mjcf.planar_calibration import calibrated, chain
from mkalpha_mj.mjcf.scene_runtime import apply_placement
from mkalpha_mj.sim.simulator import Simulator
from mkalpha_mj.world.arenas import build_arena
from mkalpha_mj.world.config import PlanarConfig, Scene, TaskConfig
from mkalpha_mj.world.layout import SensorLayout

LAYOUTS = {"paper": SensorLayout.from_genome("101000010000010"), "uniform": SensorLayout.uniform()}


@pytest.mark.parametrize("arena", ["maze", "box", "complex"])
@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_planar_scenes_step_warning_free_and_stay_in_the_plane(arena: str, layout: str) -> None:
    """Every planar scene steps 2 s of random servo targets with no MuJoCo warning, a finite
    state, the robot on its three planar joints only (x, y, yaw), loose objects included."""
    arena_geom = build_arena(arena, 1)
    model, index = build_model(LAYOUTS[layout], arena_geom, planar=PlanarConfig())
    assert index.planar and index.wheel_actuators == (-1, -1)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    sim_draws = Simulator(Scene(layout=LAYOUTS[layout].spec, arena=arena, arena_seed=1, fidelity="planar"))
    apply_placement(model, data, index, arena_geom, sim_draws.draws(3).placement)
    a = index.qpos_adr
    steps = round(2.0 / model.opt.timestep)
    for _ in range(steps // 5):
        for k, act in enumerate(index.planar_actuators):
            data.ctrl[act] = data.qpos[a + k] + rng.uniform(-0.02, 0.02) * (10 if k == 2 else 1)
        mujoco.mj_step(model, data, 5)
    assert all(w.number == 0 for w in data.warning)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    body = index.chassis_body
    assert abs(float(data.xpos[body][2])) < 1e-12  # the chassis frame never leaves the floor plane


def test_planar_loose_objects_rest_on_the_floor() -> None:
    """In the complex arena the loose objects of a planar scene rest where they were placed
    (within 5 mm, velocities ~0) through 5 s: only the bumper's contacts are stiffened; with
    MuJoCo's 20 ms default on the floor at a 50 ms step and the safety clamp off, they flew
    off (z of 126 m) without a single MuJoCo warning."""
    sim = Simulator(Scene(arena="complex", fidelity="planar"))
    m, d, idx = sim.model, sim.data, sim.index
    apply_placement(m, d, idx, sim.arena, sim.draws(2).placement)
    loose = [q for q in idx.obstacle_qpos_adr if q >= 0]
    assert loose
    start = np.array([d.qpos[q : q + 3] for q in loose])
    mujoco.mj_step(m, d, round(5.0 / m.opt.timestep))
    end = np.array([d.qpos[q : q + 3] for q in loose])
    assert np.abs(end - start).max() < 0.005
    assert float(np.abs(d.qvel).max()) < 1e-3
    bumper = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "bumper")
    assert m.geom_solref[bumper][0] == pytest.approx(PlanarConfig().contact_timeconst_s)
    others = [g for g in range(m.ngeom) if g != bumper and (m.geom_contype[g] or m.geom_conaffinity[g])]
    assert all(m.geom_solref[g][0] >= 2 * m.opt.timestep for g in others)


def test_planar_primitives_cover_what_the_wheeled_ones_do() -> None:
    """The calibration (step_scale, turn_scale): three forward steps and three 15-degree left
    turns from rest cover the wheeled model's distance within 1 mm and its angle within
    1 degree, both measured here in the same run."""
    wheeled, planar = Scene(arena="box"), Scene(arena="box", fidelity="planar")
    dw, _ = chain(wheeled, 0)
    dp, _ = chain(planar, 0)
    _, tw = chain(wheeled, 2)
    _, tp = chain(planar, 2)
    assert 0.05 < dw < 0.06
    assert abs(dp - dw) < 1e-3, (dp, dw)
    assert 40 < tw < 47
    assert abs(tp - tw) < 1.0, (tp, tw)


def test_the_default_scales_are_the_calibration_procedures() -> None:
    """PlanarConfig's default step and turn scales are what planar_calibration.calibrated finds
    for its other defaults (to 0.002), and a planar config calibrated that way matches the
    wheeled chains to 0.1 mm and 0.05 degrees (the procedure is exact, not a fit)."""
    cal = calibrated(PlanarConfig())
    assert abs(cal.step_scale - PlanarConfig().step_scale) < 0.002
    assert abs(cal.turn_scale - PlanarConfig().turn_scale) < 0.002
    tuned = Scene(fidelity="planar", planar=calibrated(PlanarConfig(timestep_s=0.0625)))
    assert abs(chain(tuned, 0)[0] - chain(Scene(), 0)[0]) < 1e-4
    assert abs(chain(tuned, 2)[1] - chain(Scene(), 2)[1]) < 0.05
    with pytest.raises(ValueError, match="forward \\(0\\) or turn-left"):
        chain(Scene(), 3)


def test_planar_push_into_a_wall_sinks_about_a_millimetre() -> None:
    """Driving forward into a wall for ten decisions: at the impact the planar bumper sinks at
    most 5 mm into it, and while it keeps pushing at most 1.5 mm (contact_timeconst_s; the
    wheeled model sinks about 1 mm; without it the planar one sank 7-10 mm), one collision is
    counted, and nothing warns."""
    from mkalpha_mj.sim.episode import CollisionTracker

    scene = Scene(arena="box", fidelity="planar")
    sim = Simulator(scene)
    m, d, idx = sim.model, sim.data, sim.index
    _xmin, ymin, xmax, ymax = sim.arena.bounds
    start = dataclasses.replace(
        sim.draws(1).placement, robot_xy=np.array([xmax - 0.12, (ymin + ymax) / 2]), robot_yaw=0.0
    )
    apply_placement(m, d, idx, sim.arena, start)
    a, (ax, ay, ath) = idx.qpos_adr, idx.planar_actuators
    tracker, deepest, last = CollisionTracker(), 0.0, 0.0
    for _ in range(10):
        x, y, th = (float(v) for v in d.qpos[a : a + 3])
        s = scene.planar.step_scale * scene.task.step_m
        d.ctrl[ax], d.ctrl[ay], d.ctrl[ath] = x + s * math.cos(th), y + s * math.sin(th), th
        mujoco.mj_step(m, d, sim.n_sub)
        found, dist = d.sensordata[idx.contact_adr], d.sensordata[idx.contact_adr + 1]
        tracker.update(found, dist)
        last = float(dist) if found > 0 else 0.0
        deepest = min(deepest, last)
    assert tracker.count == 1
    assert -0.005 <= deepest < 0.0
    assert -0.0015 <= last < 0.0
    assert all(w.number == 0 for w in d.warning)


def test_planar_episodes_are_deterministic_and_differ_from_wheeled() -> None:
    """The same (table, seed) gives the same planar episode twice, and the planar scene has its
    own cache key (so a shared cache never serves a wheeled result for it)."""
    task = TaskConfig(decisions=80)
    table = (0, 1, 2, 1, 2, 1, 2, 1, 1, 1, 2, 1, 2, 1, 2, 1)
    a = Simulator(Scene(task=task, fidelity="planar")).run(table, 7, full=True)
    b = Simulator(Scene(task=task, fidelity="planar")).run(table, 7, full=True)
    assert a.row() == b.row()
    np.testing.assert_array_equal(a.trajectory, b.trajectory)
    assert Scene(fidelity="planar").key != Scene().key
    assert Scene().key == Scene(fidelity="wheeled").key


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"omega": 0}, "omega must be positive"),
        ({"omega": float("nan")}, "omega must be positive, got nan"),
        ({"timestep_s": 0.5}, r"timestep_s must be in \[1e-05, 0.25\], got 0.5"),
        ({"step_scale": -1.0}, "step_scale must be positive"),
        ({"lateral_damping": -3.0}, "lateral_damping must be >= 0"),
        ({"turn_scale": True}, "turn_scale must be positive, got True"),
        ({"contact_timeconst_s": float("inf")}, "contact_timeconst_s must be >= 0, got inf"),
    ],
)
def test_bad_planar_settings_are_refused(kwargs: dict, match: str) -> None:
    """Each bad PlanarConfig value is a ValueError naming the field."""
    with pytest.raises(ValueError, match=match):
        PlanarConfig(**kwargs)


def test_bad_fidelity_and_timestep_mismatch_are_refused() -> None:
    """An unknown fidelity, or a decision period that is no whole number of planar steps."""
    with pytest.raises(ValueError, match="unknown fidelity 'hover'"):
        Scene(fidelity="hover")
    with pytest.raises(ValueError, match="whole number of timesteps"):
        Scene(fidelity="planar", planar=PlanarConfig(timestep_s=0.06))


def test_mjcf_cli_writes_a_planar_scene_the_viewer_loads(tmp_path: Path) -> None:
    """`mkalpha mjcf --fidelity planar` writes a standalone scene: it compiles from the file, its
    home keyframe holds the robot still (the servo targets are in the keyframe), warning-free."""
    out = tmp_path / "planar.xml"
    assert cli.main(["mjcf", "--fidelity", "planar", "-o", str(out)]) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    home = data.qpos[:3].copy()
    mujoco.mj_step(model, data, 40)
    np.testing.assert_allclose(data.qpos[:3], home, atol=1e-3)
    assert all(w.number == 0 for w in data.warning)
    robot = tmp_path / "robot.xml"
    assert cli.main(["mjcf", "--fidelity", "planar", "--robot-only", "-o", str(robot)]) == 0
    assert mujoco.MjModel.from_xml_path(str(robot)).njnt == 3


def test_a_planar_runs_recorded_best_episode_is_planar() -> None:
    """``evolve --record`` records the best controller in the run's own fidelity (it was traced in
    the wheeled model whatever the run's fidelity)."""
    from mkalpha_mj.controllers.files import Controller
    from mkalpha_mj.controllers.reference import reference_tables
    from mkalpha_mj.evolve.controllers.config import EvolutionConfig
    from mkalpha_mj.evolve.controllers.run import _best_episode
    from mkalpha_mj.sim import trace

    config = EvolutionConfig.preset("gp", "smoke", fidelity="planar")
    scene = config.scene
    table = reference_tables(scene.layout)["hand_reactive"][0]
    best = Controller.from_table(table, scene.layout)
    got = _best_episode(config, 3, best)
    want = trace.trace_recorded_episode(table, scene, 3)
    np.testing.assert_array_equal(got.metrics.trajectory, want.metrics.trajectory)
    wheeled = trace.trace_recorded_episode(table, dataclasses.replace(scene, fidelity="wheeled"), 3)
    assert not np.array_equal(got.metrics.trajectory, wheeled.metrics.trajectory)


def test_planar_chassis_slides_further_along_a_wall_than_wheels_and_grip_holds_it() -> None:
    """The wall-slide primitive (docs/decisions.md D12, studies/planar_walls.py): 12 forward steps into a wall
    at 10 degrees from its normal. The wheeled robot slides about 6 mm along it, the default
    planar chassis (free in the plane) about twice as far; a sideways grip of 150 N s/m brings
    the planar slide back near the wheeled one. Both push up to the wall and stay out of it."""
    from mkalpha_mj.mjcf.planar_calibration import wall_slide

    wheeled = wall_slide(Scene(), 10.0)
    free = wall_slide(Scene(fidelity="planar"), 10.0)
    grip = wall_slide(Scene(fidelity="planar", planar=PlanarConfig(lateral_damping=150.0)), 10.0)
    assert 3.0 < wheeled.slide_mm < 9.0
    assert free.slide_mm > 1.5 * wheeled.slide_mm
    assert abs(grip.slide_mm - wheeled.slide_mm) < 0.5 * (free.slide_mm - wheeled.slide_mm)
    for w in (wheeled, free, grip):
        assert 5.0 < w.push_mm < 12.0  # the 1 cm gap closed, at most a millimetre or two into the wall
