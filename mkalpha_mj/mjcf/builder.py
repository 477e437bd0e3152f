"""MKalpha and its arenas as MJCF, built with MuJoCo's own ``MjSpec`` (paper §2, §3).

The robot (§2): a 10 cm cylinder, 10 cm tall, on two wheels driven by
torque-limited position servos (the two geared 5 V DC motors, each decision
turning a wheel by a set angle), with two frictionless casters, and one
infrared rangefinder per sensor of the layout, on a named site on the rim at
the sensor's angle, pointing radially outward (cutoff 10 cm; the 2 cm minimum
range is applied by the percepts, :mod:`mkalpha_mj.percepts`).

Modelling choices, each one a measured fact of ``docs/design.md``, "MuJoCo facts":

* the chassis collides through one sphere of the body's radius (``bumper``),
  the cylinder is kept for looks and mass: cheaper and the same against walls;
* walls are geoms of the world body; fixed and moving obstacles are mocap
  bodies (re-placed per episode without recompiling); loose objects are free
  bodies;
* collision bits: floor, wheels, casters and loose objects share bit 1;
  the bumper, walls, obstacles and loose objects share bit 2, so the
  bumper meets only walls and obstacles (every bumper contact is a collision)
  and walls never meet each other or the floor;
* casters have ``condim=1`` and ``priority=1`` (else the floor's friction wins
  and the robot crawls); most of the mass sits low (else the robot pitches
  on its casters when it starts and stops);
* the wheel servos have no torque clamp, glide to their targets (a 50 ms
  target filter) and are critically damped at a speed the 25 ms step
  resolves: a forward step from rest covers 1.96 cm of its 2 cm, a turn from
  rest lands within 0.3 degrees of its drawn angle (measured; see README);
* the bumper has ``gap`` = :attr:`~mkalpha_mj.world.config.RobotConfig.collision_release_m`: MuJoCo 4
  reports contacts up to that distance without forces, which gives the
  collision counter its release hysteresis (:mod:`mkalpha_mj.sim.episode`).

Building a scene returns the model and a
:class:`~mkalpha_mj.mjcf.scene_runtime.SceneIndex`, a map from the paper's parts
(sensor k, wheels, bumper, obstacles) to MuJoCo ids and addresses, read from
the compiled model by name (:mod:`mkalpha_mj.mjcf.scene_runtime`, with the placement
and the decision step); the arena's elements are :mod:`mkalpha_mj.mjcf.arena`'s.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from mkalpha_mj.mjcf.arena import BIT_GROUND, BIT_OBSTACLE, add_arena, add_scene_dressing
from mkalpha_mj.mjcf.planar import PLANAR_JOINTS, add_planar_robot, set_contact_times, tune_planar_servos
from mkalpha_mj.mjcf.scene_runtime import (
    BUMPER,
    CONTACT_SENSOR,
    ROBOT_BODY,
    ROOT_JOINT,
    WHEELS,
    SceneIndex,
    apply_placement,
    exact_speedups,
    index_model,
    quat_z,
    sensor_name,
)
from mkalpha_mj.world.arenas import Arena
from mkalpha_mj.world.config import PlanarConfig, RobotConfig
from mkalpha_mj.world.layout import SensorLayout
from mkalpha_mj.world.placement import EpisodePlacement, place_episode

__all__ = [
    "build_model",
    "robot_spec",
    "scene_spec",
]


def _outward_quat(angle: float) -> np.ndarray:
    """Orientation whose +z axis points along (cos a, sin a, 0): rangefinders cast along +z."""
    q = np.zeros(4)
    mujoco.mju_mulQuat(q, quat_z(angle), np.array([math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0]))
    return q


# --------------------------------------------------------------------------- robot
def _add_robot_defaults(spec: mujoco.MjSpec, cfg: RobotConfig) -> None:
    top = spec.add_default("mkalpha", spec.default)
    visual = spec.add_default("visual", top)
    visual.geom.contype = 0
    visual.geom.conaffinity = 0
    visual.geom.group = 2
    visual.geom.density = 0.0
    bumper = spec.add_default("bumper", top)
    bumper.geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
    bumper.geom.contype = BIT_OBSTACLE
    bumper.geom.conaffinity = BIT_OBSTACLE
    bumper.geom.group = 3
    bumper.geom.mass = 0.0
    bumper.geom.condim = 1
    bumper.geom.gap = cfg.collision_release_m
    bumper.geom.rgba = [0.9, 0.3, 0.2, 0.15]
    wheel = spec.add_default("wheel", top)
    wheel.geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
    wheel.geom.contype = BIT_GROUND
    wheel.geom.conaffinity = BIT_GROUND
    wheel.geom.group = 3
    wheel.geom.condim = 3
    wheel.geom.friction = [cfg.floor_friction, 0.005, 0.0001]
    if cfg.floor_friction != 1.0:  # the wheel's friction, not the larger of wheel's and floor's
        wheel.geom.priority = 1
    wheel.joint.type = mujoco.mjtJoint.mjJNT_HINGE
    wheel.joint.axis = [0.0, 1.0, 0.0]
    wheel.joint.armature = cfg.wheel_armature
    caster = spec.add_default("caster", top)
    caster.geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
    caster.geom.contype = BIT_GROUND
    caster.geom.conaffinity = BIT_GROUND
    caster.geom.group = 3
    caster.geom.condim = 1
    caster.geom.priority = 1
    caster.geom.friction = [0.0, 0.0, 0.0]
    caster.geom.mass = 0.002
    ir = spec.add_default("ir_sensor", top)
    ir.site.type = mujoco.mjtGeom.mjGEOM_BOX
    ir.site.size = [0.004, 0.007, 0.002]
    ir.site.rgba = [0.1, 0.1, 0.9, 1.0]
    ir.site.group = 4


def _add_robot(
    spec: mujoco.MjSpec,
    layout: SensorLayout,
    cfg: RobotConfig,
    free: bool = True,
    planar: PlanarConfig | None = None,
) -> None:
    """Add the robot body (with its free joint ``root`` when ``free``), its actuators and
    its sensors to ``spec``.

    With ``planar`` the chassis is the planar fidelity's (:mod:`mkalpha_mj.mjcf.planar`):
    no wheels or casters, slide x / slide y / hinge yaw servos instead of the free
    joint; everything else (shell, bumper, sensors, camera) is the same.
    """
    _add_robot_defaults(spec, cfg)
    r = cfg.radius_m
    body_z = cfg.ground_clearance_m + cfg.height_m / 2
    grey = spec.add_material(name="mkalpha_shell", rgba=[0.28, 0.28, 0.32, 1.0])  # dark on the floor
    del grey
    spec.add_material(name="mkalpha_wheel", rgba=[0.1, 0.1, 0.1, 1.0])
    if planar is not None:
        root = add_planar_robot(spec, layout, cfg, planar)
    else:
        root = spec.worldbody.add_body(name=ROBOT_BODY, pos=[0.0, 0.0, 0.0], childclass="mkalpha")
    if free and planar is None:
        # The free joint takes the robot's own class: left to the default, MjSpec writes
        # class="main" explicitly, which dm_control.mjcf cannot resolve once it namespaces
        # the robot's classes on attach ("unknown default class name 'mkalpha/main'").
        root.add_joint(name=ROOT_JOINT, type=mujoco.mjtJoint.mjJNT_FREE, default=spec.find_default("mkalpha"))
    root.add_geom(
        name="shell",
        default=spec.find_default("visual"),
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[r, cfg.height_m / 2, 0.0],
        pos=[0.0, 0.0, body_z],
        mass=cfg.mass_kg * (1.0 - cfg.low_mass_share),
        material="mkalpha_shell",
    )
    root.add_geom(
        name="battery",
        default=spec.find_default("visual"),
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.6 * r, 0.5 * r, 0.012],
        pos=[0.0, 0.0, cfg.ground_clearance_m + 0.014],
        mass=cfg.mass_kg * cfg.low_mass_share,
        rgba=[0.2, 0.2, 0.25, 1.0],
    )
    root.add_geom(
        name="nose",
        default=spec.find_default("visual"),
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.01, 0.004, 0.002],
        pos=[r - 0.012, 0.0, body_z + cfg.height_m / 2 + 0.002],
        rgba=[0.9, 0.2, 0.2, 1.0],
    )
    root.add_geom(
        name=BUMPER, default=spec.find_default("bumper"), size=[r, 0.0, 0.0], pos=[0.0, 0.0, body_z]
    )
    if planar is None:
        _add_wheels(spec, root, cfg)
    else:
        _add_planar_wheel_discs(spec, root, cfg)
    for k, angle in enumerate(layout.angles_rad):
        root.add_site(
            name=f"{sensor_name(k)}_site",
            default=spec.find_default("ir_sensor"),
            pos=[r * math.cos(angle), r * math.sin(angle), cfg.sensor_height_m],
            quat=_outward_quat(angle),
        )
    root.add_camera(
        name="follow",
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
        pos=[-0.35, 0.0, 0.35],
        xyaxes=[0.0, -1.0, 0.0, 0.7, 0.0, 0.7],
    )
    for k in range(layout.n_sensors):
        sen = spec.add_sensor(
            name=sensor_name(k),
            type=mujoco.mjtSensor.mjSENS_RANGEFINDER,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=f"{sensor_name(k)}_site",
        )
        sen.cutoff = cfg.sensor_cutoff_m
        sen.intprm[0] = 1  # plain distance reading (the MjSpec trap of notes/mujoco.md)
    contact = spec.add_sensor(
        name=CONTACT_SENSOR,
        type=mujoco.mjtSensor.mjSENS_CONTACT,
        objtype=mujoco.mjtObj.mjOBJ_GEOM,
        objname=BUMPER,
    )
    contact.intprm[0] = 1 | 8  # data = found | dist
    contact.intprm[1] = 1  # reduce = mindist
    contact.intprm[2] = 1  # num = 1


def _add_wheels(spec: mujoco.MjSpec, root: mujoco.MjsBody, cfg: RobotConfig) -> None:
    """The wheeled chassis' casters, wheels and wheel motors."""
    r = cfg.radius_m
    caster_r = cfg.ground_clearance_m
    for name, x in (("caster_front", 0.8 * r), ("caster_back", -0.8 * r)):
        root.add_geom(
            name=name,
            default=spec.find_default("caster"),
            size=[caster_r, 0.0, 0.0],
            pos=[x, 0.0, caster_r],
        )
    for name, side in ((WHEELS[0], 1.0), (WHEELS[1], -1.0)):
        wheel = root.add_body(name=name, pos=[0.0, side * cfg.wheel_track_m / 2, cfg.wheel_radius_m])
        wheel.add_joint(name=f"{name}_joint", default=spec.find_default("wheel"))
        wheel.add_geom(
            name=f"{name}_tyre",
            default=spec.find_default("wheel"),
            size=[cfg.wheel_radius_m, 0.0, 0.0],
            mass=cfg.wheel_mass_kg,
        )
        wheel.add_geom(
            name=f"{name}_disc",
            default=spec.find_default("visual"),
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[cfg.wheel_radius_m, 0.004, 0.0],
            quat=[math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0],
            material="mkalpha_wheel",
        )
    for name in WHEELS:
        act = spec.add_actuator(
            name=f"{name}_motor", target=f"{name}_joint", trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        if cfg.motor_timeconst_s > 0:
            act.set_to_position(kp=cfg.motor_kp, kv=cfg.motor_kv, timeconst=cfg.motor_timeconst_s)
        else:
            act.set_to_position(kp=cfg.motor_kp, kv=cfg.motor_kv)
        act.ctrllimited = 0
        # No force limit: a clamped servo force breaks MuJoCo's implicit integration of its
        # damping (the clamp's derivative is ignored), which made turns chatter. The tyres'
        # grip bounds what reaches the floor.
        act.forcelimited = 0


def _add_planar_wheel_discs(spec: mujoco.MjSpec, root: mujoco.MjsBody, cfg: RobotConfig) -> None:
    """The wheels of the planar chassis: for looks only (no joint, mass or contact)."""
    for name, side in ((WHEELS[0], 1.0), (WHEELS[1], -1.0)):
        root.add_geom(
            name=f"{name}_disc",
            default=spec.find_default("visual"),
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[cfg.wheel_radius_m, 0.004, 0.0],
            pos=[0.0, side * cfg.wheel_track_m / 2, cfg.wheel_radius_m],
            quat=[math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0],
            material="mkalpha_wheel",
        )


def _set_options(spec: mujoco.MjSpec, cfg: RobotConfig) -> None:
    spec.option.timestep = cfg.timestep_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.compiler.degree = False
    if not cfg.solver_warmstart:
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_WARMSTART)
    if cfg.sleep:
        spec.option.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SLEEP)


def robot_spec(
    layout: SensorLayout,
    config: RobotConfig | None = None,
    free_joint: bool = False,
    planar: PlanarConfig | None = None,
) -> mujoco.MjSpec:
    """The robot alone, to compose into other scenes (``models/mkalpha/robot.xml``).

    By default the robot has no free joint: the model it is attached to gives it one,
    as dm_control does (``frame = arena.attach(robot); frame.add("freejoint")``), and as
    ``MjSpec`` does (``body = frame.attach_body(...); body.add_freejoint()``): a free joint
    inside the robot would sit below dm_control's attachment body, which MuJoCo refuses.
    ``free_joint=True`` adds the robot's own (``root``), for loading the file alone.
    With ``planar`` it is the planar fidelity's robot (``robot_planar.xml``), whose
    x, y and yaw joints are its own.
    """
    cfg = config or RobotConfig()
    spec = mujoco.MjSpec()
    spec.modelname = "mkalpha" if planar is None else "mkalpha_planar"
    _set_options(spec, cfg)
    if planar is not None:
        spec.option.timestep = planar.timestep_s
    _add_robot(spec, layout, cfg, free=free_joint, planar=planar)
    if planar is not None:
        tune_planar_servos(spec, planar)
        set_contact_times(spec, planar, BUMPER)
    return spec


def scene_spec(
    layout: SensorLayout,
    arena: Arena,
    config: RobotConfig | None = None,
    placement: EpisodePlacement | None = None,
    bodies_at_home: bool = True,
    planar: PlanarConfig | None = None,
) -> mujoco.MjSpec:
    """Robot plus arena as one standalone scene, with a ``home`` keyframe.

    With ``bodies_at_home`` the bodies themselves sit at the placement too, so ``qpos0`` is
    the home pose (before its half-second settle) and loading the file alone shows a
    sensible scene. :func:`build_model` compiles without it: MuJoCo computes a few solver
    constants (``dof_invweight0``, ``body_invweight0``) at ``qpos0``, and moving it changes
    them in the 12th digit, enough to change episodes bit for bit; with the bodies at the
    origin every result stays what it was.

    Args:
        layout: Sensor layout of the robot.
        arena: Arena geometry.
        config: Robot settings.
        placement: Obstacle and robot placement for the keyframe; by default the
            first placement drawn from the arena seed.
        planar: The planar fidelity's settings, or ``None`` for the wheeled robot.
    """
    cfg = config or RobotConfig()
    spec = mujoco.MjSpec()
    spec.modelname = f"mkalpha_{arena.name}" if planar is None else f"mkalpha_{arena.name}_planar"
    _set_options(spec, cfg)
    if planar is not None:
        spec.option.timestep = planar.timestep_s
    add_scene_dressing(spec, arena)
    _add_robot(spec, layout, cfg, planar=planar)
    add_arena(spec, arena)
    if planar is not None:
        tune_planar_servos(spec, planar)
        set_contact_times(spec, planar, BUMPER)
    where = placement or place_episode(arena, np.random.default_rng(arena.seed), robot_radius_m=cfg.radius_m)
    if bodies_at_home:
        _place_bodies(spec, arena, where)
    model = spec.compile()
    index = index_model(model, layout, arena)
    data = mujoco.MjData(model)
    apply_placement(model, data, index, arena, where)
    key = spec.add_key(
        name="home",
        qpos=data.qpos.tolist(),
        mpos=data.mocap_pos.ravel().tolist(),
        mquat=data.mocap_quat.ravel().tolist(),
    )
    if planar is not None:  # the planar servos hold the home pose (their targets are absolute)
        key.ctrl = data.ctrl.tolist()
    return spec


def _place_bodies(spec: mujoco.MjSpec, arena: Arena, placement: EpisodePlacement) -> None:
    """Write ``placement`` (before settling) into the bodies' own positions, so that the
    model's ``qpos0`` and mocap reset are the home pose: a viewer or ``mj_forward`` on the
    bare model shows the robot and the obstacles where the ``home`` keyframe has them, not
    all at the origin. Episodes do not depend on it: :func:`apply_placement` resets the
    data and then sets every placed coordinate."""
    robot = spec.body(ROBOT_BODY)
    pose = (float(placement.robot_xy[0]), float(placement.robot_xy[1]), float(placement.robot_yaw))
    robot.pos = [pose[0], pose[1], 0.0]
    robot.quat = quat_z(pose[2])
    if spec.joint(PLANAR_JOINTS[0]) is not None:
        # Planar: MuJoCo moves a joint by ``qpos - ref`` from the body's own pose, and a slide
        # axis turns with the body. With each ``ref`` the home coordinate and the slide axes
        # turned back by the home yaw, qpos stays the robot's world (x, y, yaw), as the
        # episodes and the servo targets read it, and qpos0 puts the robot at home.
        c, s = math.cos(pose[2]), math.sin(pose[2])
        spec.joint(PLANAR_JOINTS[0]).axis = [c, -s, 0.0]
        spec.joint(PLANAR_JOINTS[1]).axis = [s, c, 0.0]
        for name, value in zip(PLANAR_JOINTS, pose, strict=True):
            spec.joint(name).ref = value
    for i, obs in enumerate(arena.obstacles):
        body = spec.body(obs.name)
        x, y = placement.obstacle_xy[i]
        body.pos = [float(x), float(y), obs.height / 2]
        body.quat = quat_z(float(placement.obstacle_yaw[i]))


def build_model(
    layout: SensorLayout, arena: Arena, config: RobotConfig | None = None, planar: PlanarConfig | None = None
) -> tuple[mujoco.MjModel, SceneIndex]:
    """Compile the scene (wheeled, or planar with ``planar``) and index its parts (bodies
    at the origin: see :func:`scene_spec`; :func:`exact_speedups` applied)."""
    model = scene_spec(layout, arena, config, bodies_at_home=False, planar=planar).compile()
    exact_speedups(model)
    return model, index_model(model, layout, arena)
