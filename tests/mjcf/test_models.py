"""The MJCF of MKalpha and its arenas (paper §2, §3; Menagerie's invariants)."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from mkalpha_mj import cli
from mkalpha_mj.mjcf import builder as mjcf
from mkalpha_mj.mjcf import models_dir, scene_runtime
from mkalpha_mj.sim.episode import percept_number
from mkalpha_mj.world.arena_geometry import Wall
from mkalpha_mj.world.arenas import ARENA_NAMES, Arena, build_arena
from mkalpha_mj.world.config import ArenaConfig, RobotConfig
from mkalpha_mj.world.layout import PAPER_GENOME, SensorLayout
from mkalpha_mj.world.placement import EpisodePlacement

ROOT = Path(__file__).resolve().parents[2]
LAYOUTS = [PAPER_GENOME, "uniform", "100000000000000", "angles:10,100,200"]


def _layout(text: str) -> SensorLayout:
    from mkalpha_mj.world.layout import parse_layout

    return parse_layout(text)


def _step_random(model: mujoco.MjModel, seconds: float, seed: int) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    rng = np.random.default_rng(seed)
    n = round(seconds / model.opt.timestep)
    for i in range(n):
        if i % 8 == 0:  # a new random wheel target every decision period
            data.ctrl[:] = data.qpos[
                [model.jnt_qposadr[model.actuator_trnid[a, 0]] for a in range(model.nu)]
            ] + rng.uniform(-1.5, 1.5, model.nu)
        mujoco.mj_step(model, data)
    return data


@pytest.mark.parametrize("arena", ARENA_NAMES)
@pytest.mark.parametrize("layout", LAYOUTS)
def test_every_scene_compiles_and_steps_without_warnings(arena: str, layout: str) -> None:
    """1 s of random commands from the home keyframe: no MuJoCo warning, finite, upright."""
    model, _ = mjcf.build_model(_layout(layout), build_arena(arena, 1))
    data = _step_random(model, 1.0, seed=len(layout))
    assert all(w.number == 0 for w in data.warning)
    assert np.all(np.isfinite(data.qpos))
    quat = data.qpos[3:7]
    assert abs(quat[1]) < 0.05 and abs(quat[2]) < 0.05  # no tipping


@pytest.mark.parametrize("layout", LAYOUTS)
def test_rangefinder_sites_sit_on_the_rim_at_the_layout_angles(layout: str) -> None:
    """Read from the compiled model: each site is on the rim at its angle, pointing outward."""
    lay = _layout(layout)
    model, index = mjcf.build_model(lay, build_arena("box"))
    cfg = RobotConfig()
    assert len(index.site_ids) == lay.n_sensors
    for k, site in enumerate(index.site_ids):
        angle = math.radians(lay.angles_deg[k])
        pos = model.site_pos[site]
        np.testing.assert_allclose(
            pos[:2], [cfg.radius_m * math.cos(angle), cfg.radius_m * math.sin(angle)], atol=1e-9
        )
        np.testing.assert_allclose(pos[2], cfg.sensor_height_m, atol=1e-12)
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, model.site_quat[site])
        z_axis = mat.reshape(3, 3)[:, 2]
        np.testing.assert_allclose(z_axis, [math.cos(angle), math.sin(angle), 0.0], atol=1e-9)
        sensor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, index.sensor_names[k])
        assert model.sensor_type[sensor] == mujoco.mjtSensor.mjSENS_RANGEFINDER
        assert model.sensor_objid[sensor] == site
        assert model.sensor_cutoff[sensor] == pytest.approx(0.10)


def _one_wall_arena(distance_from_sensor: float) -> Arena:
    face = 0.05 + distance_from_sensor  # sensor 0 sits on the rim at x = 0.05, looking along +x
    wall = Wall("target", (face + 0.01, 0.0), (0.01, 0.02), 0.15)  # short: only sensor 0 sees it
    cfg = ArenaConfig()
    return Arena(
        "box",
        0,
        cfg,
        (-1.0, -1.0, 1.0, 1.0),
        (wall,),
        (),
        (),
        ((-1, -1, 1, 1),),
        ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)),
    )


@pytest.mark.parametrize(("distance", "seen"), [(0.03, True), (0.12, False), (0.015, False)])
def test_a_wall_triggers_a_sensor_only_between_2_and_10_cm(distance: float, seen: bool) -> None:
    """A wall 3 cm ahead of a sensor triggers it; at 12 cm (beyond range) or 1.5 cm
    (inside the 2 cm blind zone) it does not."""
    arena = _one_wall_arena(distance)
    lay = SensorLayout.from_genome(PAPER_GENOME)
    model, index = mjcf.build_model(lay, arena)
    data = mujoco.MjData(model)
    here = EpisodePlacement(
        np.zeros((0, 2)),
        np.zeros(0),
        np.zeros((0, 2)),
        np.zeros((0, 2)),
        np.zeros(0),
        np.array([0.0, 0.0]),
        0.0,
    )
    scene_runtime.apply_placement(model, data, index, arena, here)
    ranges = data.sensordata[list(index.range_adr)]
    assert ranges[0] == pytest.approx(distance, abs=1e-6) or not seen
    bits = percept_number(ranges, 0.02, 0.10)
    assert bool(bits & 1) is seen
    assert bits & ~1 == 0  # the other sensors look elsewhere


def test_models_directory_has_no_drift() -> None:
    """models/ holds exactly what the generator builds now (regenerate with `make models`)."""
    for rel, text in models_dir.generate().items():
        path = ROOT / "models" / rel
        assert path.is_file(), f"models/{rel} is missing: run `make models`"
        assert path.read_text() == text, f"models/{rel} drifted: run `make models`"


@pytest.mark.parametrize("arena", ARENA_NAMES)
def test_menagerie_scenes_load_alone_and_step_cleanly(arena: str) -> None:
    """models/mkalpha/scene_<arena>.xml loads by itself, has its cameras and keyframe, and steps cleanly."""
    model = mujoco.MjModel.from_xml_path(str(ROOT / "models" / "mkalpha" / f"scene_{arena}.xml"))
    for name in ("top", "follow"):
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name) >= 0
    assert model.nkey == 1
    data = _step_random(model, 1.0, seed=3)
    assert all(w.number == 0 for w in data.warning)


def _touching(model: mujoco.MjModel, data: mujoco.MjData) -> set[tuple[str, str]]:
    return {
        tuple(sorted((model.geom(c.geom1).name, model.geom(c.geom2).name)))  # type: ignore[misc]
        for c in data.contact[: data.ncon]
    }


@pytest.mark.parametrize("arena", ARENA_NAMES)
def test_scene_qpos0_is_the_home_pose(arena: str) -> None:
    """The bare scene file (no keyframe loaded) puts the robot and the obstacles at the home
    placement: mj_forward finds only floor contacts (none of the bumper, a wall or an
    obstacle), qpos0 matches the home keyframe up to its settle, and 80 steps leave the
    robot where it was (on main, everything sat at the origin and the robot was pushed out)."""
    model = mujoco.MjModel.from_xml_path(str(ROOT / "models" / "mkalpha" / f"scene_{arena}.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    for c in data.contact[: data.ncon]:
        assert floor in (c.geom1, c.geom2), _touching(model, data)
    key = model.key("home")
    np.testing.assert_allclose(model.qpos0[:2], key.qpos[:2], atol=1e-9)  # the settle only sinks it
    np.testing.assert_allclose(model.qpos0[2], 0.0, atol=1e-12)
    assert abs(key.qpos[2]) < 1e-3
    if model.nmocap:
        np.testing.assert_allclose(data.mocap_pos.ravel(), key.mpos, atol=1e-9)
        np.testing.assert_allclose(data.mocap_quat.ravel(), key.mquat, atol=1e-9)
    start = data.qpos[:2].copy()
    mujoco.mj_step(model, data, 80)
    assert np.linalg.norm(data.qpos[:2] - start) < 1e-3
    assert all(w.number == 0 for w in data.warning)


def test_simulation_model_keeps_bodies_at_the_origin_and_the_file_agrees() -> None:
    """build_model (every episode's model) compiles with the bodies at the origin, so its
    solver constants and hence all results are those of main; the written scene (bodies at
    home) gives the same maze state to 1e-6 after placing another pose (it differs only
    in constants MuJoCo computes at qpos0, in the 12th digit; loose objects amplify that)."""
    from mkalpha_mj.world.placement import place_episode

    layout = SensorLayout.from_genome(PAPER_GENOME)
    arena = build_arena("maze", 0)  # fixed and moving obstacles
    sim, index = mjcf.build_model(layout, arena)
    assert np.all(sim.qpos0[:2] == 0.0) and np.all(sim.body_pos[index.chassis_body] == 0.0)
    written = mujoco.MjModel.from_xml_string(mjcf.scene_spec(layout, arena).to_xml())
    assert np.linalg.norm(written.qpos0[:2]) > 0.1
    placement = place_episode(arena, np.random.default_rng(12))
    states = []
    for model in (sim, written):
        data = mujoco.MjData(model)
        scene_runtime.apply_placement(
            model, data, scene_runtime.index_model(model, layout, arena), arena, placement
        )
        mujoco.mj_step(model, data, 40)
        states.append(np.concatenate([data.qpos, data.qvel, data.mocap_pos.ravel(), data.sensordata]))
    np.testing.assert_allclose(states[0], states[1], atol=1e-6)


def test_robot_xml_attaches_with_dm_control_mjcf() -> None:
    """dm_control.mjcf composes models/mkalpha/robot.xml into another model: attach, give the
    attachment frame a free joint, compile with mjcf.Physics, and the robot rests on the floor
    with its namespaced sensors (on main: "unknown default class name 'mkalpha/main'")."""
    from dm_control import mjcf as dm_mjcf

    arena = dm_mjcf.RootElement(model="arena")
    arena.option.timestep = 0.025
    arena.option.integrator = "implicitfast"
    arena.worldbody.add("geom", name="floor", type="plane", size=[1, 1, 0.1], contype=1, conaffinity=1)
    robot = dm_mjcf.from_path(str(ROOT / "models" / "mkalpha" / "robot.xml"))
    frame = arena.worldbody.attach(robot)
    frame.pos = [0.3, -0.2, 0.0]
    frame.add("freejoint")
    physics = dm_mjcf.Physics.from_mjcf_model(arena)
    physics.step(40)
    assert physics.model.nsensor == 5
    assert physics.named.data.sensordata["mkalpha/ir0"].shape == (1,)
    xy = physics.named.data.xpos["mkalpha/mkalpha"][:2]
    np.testing.assert_allclose(xy, [0.3, -0.2], atol=1e-3)
    assert abs(physics.named.data.xpos["mkalpha/mkalpha"][2]) < 1e-3


def test_robot_xml_attaches_with_mjspec() -> None:
    """MuJoCo's own MjSpec.attach composes robot.xml into a frame of another spec; with a free
    joint added, the robot drives forward under its motors."""
    parent = mujoco.MjSpec()
    parent.option.timestep = 0.025
    parent.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    parent.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    child = mujoco.MjSpec.from_file(str(ROOT / "models" / "mkalpha" / "robot.xml"))
    frame = parent.worldbody.add_frame(pos=[0.1, 0.2, 0.0])
    body = frame.attach_body(child.body(scene_runtime.ROBOT_BODY), "r1/", "")
    body.add_freejoint(name="r1/root")
    model = parent.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, "r1/ir0") >= 0
    for name in ("r1/left_wheel_motor", "r1/right_wheel_motor"):
        data.actuator(name).ctrl = 2.0  # rad of wheel: about 3 cm forward
    mujoco.mj_step(model, data, 40)
    assert data.qpos[0] > 0.1 + 0.02 and abs(data.qpos[1] - 0.2) < 0.01
    assert all(w.number == 0 for w in data.warning)


def test_mjcf_command_writes_a_standalone_scene(tmp_path: Path) -> None:
    """`mkalpha mjcf` writes one self-contained file that MuJoCo loads (the viewer's input)."""
    out = tmp_path / "scene.xml"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "mkalpha_mj.cli",
            "mjcf",
            "--layout",
            PAPER_GENOME,
            "--arena",
            "complex",
            "--seed",
            "3",
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
        env={**os.environ, "MUJOCO_GL": "egl"},
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    text = out.read_text()
    assert "<include" not in text
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.nmesh == 2 and model.nsensor == 5


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--layout", "1111100000000000"], "genes"),
        (["--layout", "111110000000000"], "the robot carries at most 4 (robot.sensors)"),
        (["--arena", "kitchen"], "unknown arena"),
        (["--seed", "-2"], "seed"),
    ],
)
def test_mjcf_command_bad_input_is_one_line(
    args: list[str], match: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Bad genome, arena or seed: exit status 2 and one line on stderr, no traceback."""
    assert cli.main(["mjcf", *args, "-o", str(tmp_path / "x.xml")]) == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and match in lines[0], err
    assert not (tmp_path / "x.xml").exists()


def test_robot_config_validation() -> None:
    """Impossible robots are refused with the bad value named."""
    with pytest.raises(ValueError, match="stick out"):
        RobotConfig(wheel_track_m=0.09)
    with pytest.raises(ValueError, match="timestep_s"):
        RobotConfig(timestep_s=0.05)
    with pytest.raises(ValueError, match="mass_kg"):
        RobotConfig(mass_kg=-1.0)


def _robot_pose(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, float]:
    body = model.body(scene_runtime.ROBOT_BODY).id
    heading = data.xmat[body].reshape(3, 3)[:, 0]
    return data.xpos[body, :2].copy(), math.atan2(heading[1], heading[0])


def _check_robot_at_home(model: mujoco.MjModel, arena: Arena, where: str) -> None:
    """The robot's body, in the world, at qpos0 and at the ``home`` keyframe: at the arena's
    first placement (the written file rounds to 6 digits), inside the arena's floor."""
    from mkalpha_mj.world.placement import place_episode

    home = place_episode(arena, np.random.default_rng(arena.seed))
    data = mujoco.MjData(model)
    for state in ("qpos0", "home"):
        if state == "home":
            mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
        mujoco.mj_forward(model, data)
        xy, yaw = _robot_pose(model, data)
        np.testing.assert_allclose(xy, home.robot_xy, atol=2e-4, err_msg=f"{where} at {state}")
        turn = math.remainder(yaw - home.robot_yaw, math.tau)
        assert abs(turn) < 1e-3, f"{where} at {state}: yaw {yaw} != {home.robot_yaw}"
        x0, y0, x1, y1 = arena.bounds
        r = RobotConfig().radius_m
        assert x0 + r < xy[0] < x1 - r and y0 + r < xy[1] < y1 - r, f"{where} at {state}: {xy}"


SCENES = sorted((ROOT / "models" / "mkalpha").glob("scene_*.xml"))


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.name)
def test_committed_scenes_load_with_the_robot_at_home(path: Path) -> None:
    """Every committed scene, wheeled and planar, shows the robot at its home pose inside the
    arena, both at qpos0 and at the home keyframe (the planar scene had it at the origin,
    against the outer wall: MuJoCo moves a slide joint by qpos - ref)."""
    arena_name = path.stem.removeprefix("scene_").removesuffix("_planar")
    _check_robot_at_home(mujoco.MjModel.from_xml_path(str(path)), build_arena(arena_name, 0), path.name)


@pytest.mark.parametrize("fidelity", ["wheeled", "planar"])
@pytest.mark.parametrize("arena", ARENA_NAMES)
def test_mjcf_output_loads_with_the_robot_at_home(tmp_path: Path, arena: str, fidelity: str) -> None:
    """``mkalpha mjcf`` of both fidelities, every arena and a non-paper layout and seed: the
    robot at home at qpos0 and at the keyframe; a planar episode model (build_model) keeps
    its joints at the origin, unchanged."""
    out = tmp_path / "scene.xml"
    argv = ["mjcf", "--layout", "angles:0,45,135,315", "--arena", arena, "--seed", "3"]
    assert cli.main([*argv, "--fidelity", fidelity, "-o", str(out)]) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    _check_robot_at_home(model, build_arena(arena, 3), f"{arena} {fidelity}")
    if fidelity == "planar":
        from mkalpha_mj.world.config import PlanarConfig

        layout = _layout("angles:0,45,135,315")
        sim, _ = mjcf.build_model(layout, build_arena(arena, 3), planar=PlanarConfig())
        assert np.all(sim.qpos0[:3] == 0.0) and np.all(sim.jnt_axis[:2] == np.eye(3)[:2])
