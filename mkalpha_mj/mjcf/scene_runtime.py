"""The compiled scene at run time: where its parts are, how they are placed, how it steps.

A scene built by :mod:`mkalpha_mj.mjcf.builder` names every part the paper speaks of
(sensor k, wheels, bumper, obstacles); :func:`index_model` reads those names
back from the compiled model into a :class:`SceneIndex`, a map from the parts
to MuJoCo ids and addresses. :func:`apply_placement` resets an episode's
start (§4: obstacles re-placed, a random start pose) and :func:`step_decision`
advances one decision; the fast engine and the dm-control task both run
through these, so they step the same model the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from mkalpha_mj.mjcf.planar import PLANAR_JOINTS
from mkalpha_mj.util import mujoco_log
from mkalpha_mj.world.arenas import Arena
from mkalpha_mj.world.layout import SensorLayout
from mkalpha_mj.world.placement import EpisodePlacement

mujoco_log.install()  # every process that steps a scene imports this module

__all__ = [
    "BUMPER",
    "CONTACT_SENSOR",
    "ROBOT_BODY",
    "ROOT_JOINT",
    "WHEELS",
    "SceneIndex",
    "apply_placement",
    "exact_speedups",
    "index_model",
    "quat_z",
    "sensor_name",
    "step_decision",
]

# The names the builder (:mod:`mkalpha_mj.mjcf.builder`) gives the robot's parts, and that
# :func:`index_model` reads back.
ROBOT_BODY = "mkalpha"
ROOT_JOINT = "root"
BUMPER = "bumper"
CONTACT_SENSOR = "bumper_contact"
WHEELS = ("left_wheel", "right_wheel")


@dataclass(frozen=True)
class SceneIndex:
    """Where the paper's parts live in a compiled model.

    Attributes:
        sensor_names: Rangefinder names in layout order (bit k of a percept).
        site_ids: Their site ids.
        range_adr: Their addresses in ``sensordata``.
        contact_adr: Address of the bumper contact sensor (found, min distance).
        chassis_body: Body id of the robot.
        bumper_geom: Geom id of the collision sphere.
        qpos_adr: Address of the robot's free joint in ``qpos`` (x, y, z, quaternion).
        qvel_adr: Its address in ``qvel``.
        wheel_actuators: Actuator ids of the left and right wheel.
        wheel_qpos_adr: ``qpos`` addresses of the left and right wheel joints.
        obstacle_names: Names of the placed obstacles, in ``Arena.obstacles`` order.
        obstacle_mocap: Mocap index of each obstacle, or -1 for loose ones.
        obstacle_qpos_adr: ``qpos`` address of each loose obstacle, or -1.
        planar_actuators: The planar fidelity's x, y and yaw servos (empty for the
            wheeled robot, whose ``qpos_adr`` is then its free joint's; a planar
            robot's ``qpos_adr`` is that of x, followed by y and yaw, and its
            ``wheel_*`` entries are -1).
    """

    sensor_names: tuple[str, ...]
    site_ids: tuple[int, ...]
    range_adr: tuple[int, ...]
    contact_adr: int
    chassis_body: int
    bumper_geom: int
    qpos_adr: int
    qvel_adr: int
    wheel_actuators: tuple[int, int]
    wheel_qpos_adr: tuple[int, int]
    obstacle_names: tuple[str, ...]
    obstacle_mocap: tuple[int, ...]
    obstacle_qpos_adr: tuple[int, ...]
    planar_actuators: tuple[int, ...] = ()

    @property
    def planar(self) -> bool:
        """Whether the robot is the planar fidelity's."""
        return bool(self.planar_actuators)


def sensor_name(k: int) -> str:
    """Name of the k-th rangefinder (layout order)."""
    return f"ir{k}"


def quat_z(angle: float) -> np.ndarray:
    """The quaternion of a rotation by ``angle`` radians about +z (a heading)."""
    return np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


def exact_speedups(model: mujoco.MjModel) -> None:
    """Switch off work that cannot change a result here (docs/decisions.md D5.3;
    ``logs/bench_wheeled_profile.md``).

    * ``mjDSBL_MIDPHASE``: the bounding-volume tree that prunes geom pairs costs
      more than it saves for a handful of geoms per body; without it the same
      contacts come out in the same order (bit-identical episodes, tested).
    * ``mjDSBL_ISLAND`` where the model has a single kinematic tree with dofs
      (the robot: maze and box; not the complex arena, whose loose objects are
      trees of their own): one island either way, bit-identical, tested.

    The scene files of ``models/`` do not carry these flags; loaded with them
    or without, they give the same results.
    """
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)
    if model.ntree <= 1:
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_ISLAND)


def index_model(model: mujoco.MjModel, layout: SensorLayout, arena: Arena) -> SceneIndex:
    """Read the :class:`SceneIndex` of a compiled scene from its element names."""

    def obj_id(kind: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(model, kind, name)
        if i < 0:
            raise ValueError(f"model has no {kind.name} named {name!r}")
        return int(i)

    names = tuple(sensor_name(k) for k in range(layout.n_sensors))
    sensors = [obj_id(mujoco.mjtObj.mjOBJ_SENSOR, n) for n in names]
    sites = [obj_id(mujoco.mjtObj.mjOBJ_SITE, f"{n}_site") for n in names]
    contact = obj_id(mujoco.mjtObj.mjOBJ_SENSOR, CONTACT_SENSOR)
    planar = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, ROOT_JOINT) < 0
    root = obj_id(mujoco.mjtObj.mjOBJ_JOINT, PLANAR_JOINTS[0] if planar else ROOT_JOINT)
    mocap, qadr = [], []
    for obs in arena.obstacles:
        body = obj_id(mujoco.mjtObj.mjOBJ_BODY, obs.name)
        mocap.append(int(model.body_mocapid[body]))
        if obs.motion == "loose":
            qadr.append(int(model.jnt_qposadr[obj_id(mujoco.mjtObj.mjOBJ_JOINT, f"{obs.name}_joint")]))
        else:
            qadr.append(-1)
    return SceneIndex(
        sensor_names=names,
        site_ids=tuple(sites),
        range_adr=tuple(int(model.sensor_adr[s]) for s in sensors),
        contact_adr=int(model.sensor_adr[contact]),
        chassis_body=obj_id(mujoco.mjtObj.mjOBJ_BODY, ROBOT_BODY),
        bumper_geom=obj_id(mujoco.mjtObj.mjOBJ_GEOM, BUMPER),
        qpos_adr=int(model.jnt_qposadr[root]),
        qvel_adr=int(model.jnt_dofadr[root]),
        wheel_actuators=(-1, -1)
        if planar
        else (
            obj_id(mujoco.mjtObj.mjOBJ_ACTUATOR, f"{WHEELS[0]}_motor"),
            obj_id(mujoco.mjtObj.mjOBJ_ACTUATOR, f"{WHEELS[1]}_motor"),
        ),
        wheel_qpos_adr=(-1, -1)
        if planar
        else tuple(  # type: ignore[arg-type]
            int(model.jnt_qposadr[obj_id(mujoco.mjtObj.mjOBJ_JOINT, f"{w}_joint")]) for w in WHEELS
        ),
        obstacle_names=tuple(o.name for o in arena.obstacles),
        obstacle_mocap=tuple(mocap),
        obstacle_qpos_adr=tuple(qadr),
        planar_actuators=tuple(obj_id(mujoco.mjtObj.mjOBJ_ACTUATOR, f"{j}_servo") for j in PLANAR_JOINTS)
        if planar
        else (),
    )


_SENSOR_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


def step_decision(model: mujoco.MjModel, data: mujoco.MjData, nstep: int) -> None:
    """Advance one decision: ``nstep`` MuJoCo steps, sensors computed only on the last.

    The percepts and the contact state are read only at the end of a decision,
    and sensors do not feed back into the dynamics, so skipping them on the
    other substeps changes no result (the fast engine and the dm-control task
    both step through here) and saves about a tenth of the step time.
    """
    if nstep > 1:
        flags = model.opt.disableflags
        model.opt.disableflags = flags | _SENSOR_OFF
        mujoco.mj_step(model, data, nstep - 1)
        model.opt.disableflags = flags
    mujoco.mj_step(model, data, 1)


def apply_placement(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    index: SceneIndex,
    arena: Arena,
    placement: EpisodePlacement,
    settle_s: float = 0.5,
) -> None:
    """Reset ``data``, put the robot and the obstacles where ``placement`` says, and let
    them settle on the floor for ``settle_s`` with the wheels held (the robot is
    placed touching the floor and sinks about half a millimetre into its soft
    contacts; without settling, its first step would slip)."""
    mujoco.mj_resetData(model, data)
    a = index.qpos_adr
    if index.planar:
        data.qpos[a : a + 3] = [placement.robot_xy[0], placement.robot_xy[1], placement.robot_yaw]
    else:
        data.qpos[a : a + 3] = [placement.robot_xy[0], placement.robot_xy[1], 0.0]
        data.qpos[a + 3 : a + 7] = quat_z(placement.robot_yaw)
    for i, obs in enumerate(arena.obstacles):
        x, y = placement.obstacle_xy[i]
        quat = quat_z(float(placement.obstacle_yaw[i]))
        if obs.motion == "loose":
            q = index.obstacle_qpos_adr[i]
            data.qpos[q : q + 3] = [x, y, obs.height / 2]
            data.qpos[q + 3 : q + 7] = quat
        else:
            m = index.obstacle_mocap[i]
            data.mocap_pos[m] = [x, y, obs.height / 2]
            data.mocap_quat[m] = quat
    mujoco.mj_forward(model, data)
    steps = round(settle_s / model.opt.timestep)
    if steps > 0:
        if index.planar:  # hold the pose; a filtered servo's state starts at its target too
            for i, act in enumerate(index.planar_actuators):
                data.ctrl[act] = data.qpos[a + i]
                if model.actuator_actadr[act] >= 0:
                    data.act[model.actuator_actadr[act]] = data.qpos[a + i]
        for act, adr in zip(index.wheel_actuators, index.wheel_qpos_adr, strict=True):
            if act >= 0:
                data.ctrl[act] = data.qpos[adr]
        mujoco.mj_step(model, data, steps)
        data.time = 0.0  # the episode starts once the robot rests
        mujoco.mj_forward(model, data)
