"""The ``planar`` fidelity: MKalpha as a rigid body driven in the plane (paper §2, docs/decisions.md D5).

The ``wheeled`` model (:mod:`mkalpha_mj.mjcf.builder`) rolls the robot on two servo
wheels and two casters; about 70% of each of its steps goes to the five floor
contacts, and its wheel servos need a 25 ms step. The paper's controller only
sees the robot at decision boundaries, and its primitives are stop-and-go
(a 2 cm step, an in-place turn), so the same behaviour can be had from a
cheaper model:

* the chassis keeps its shell, bumper sphere, rangefinder sites and contact
  sensor, but has no wheels or casters and no floor contact: three joints
  (slide ``x``, slide ``y``, hinge ``yaw``, all in the world frame) carry it;
* each joint is a position servo; a command sets the targets relative to where
  the robot is, exactly as the wheeled model sets its wheel targets relative to
  the wheels: a forward/backward step moves the ``(x, y)`` target by
  ``step_scale * step_m`` along the heading, a turn moves the ``yaw`` target by
  ``turn_scale`` times the drawn angle;
* the servos are critically damped at ``omega`` rad/s for the chassis' own
  mass and yaw inertia (read from the compiled model, :func:`tune_planar_servos`);
* walls, obstacles, movers, loose objects, rangefinders, the bumper's release
  gap and the collision rule are those of the wheeled scene, unchanged.

**Calibration** (measured against the wheeled model, ``studies/fidelity.py``;
each setting was chosen from a physical match, never from the validation's
rank correlation):

* timestep 50 ms (5 steps a decision instead of 10, no floor contacts);
* ``omega`` 20 rad/s with no target filter: the servo's push into a wall,
  ``kp`` times the 2 cm step, is then about 2.3 N, the order of the tyres'
  grip (mu m g = 2.9 N) that bounds the wheeled robot's push. A stiffer servo
  (40 rad/s) pushed 9 N, sank 7-10 mm into walls against the wheeled model's
  1 mm and counted 1.4x the collisions; a clamped force chattered;
* ``contact_timeconst_s`` 50 ms: the wheeled model's contacts act at MuJoCo's
  floor of twice its 25 ms step; at a 50 ms step the same floor would double
  it, and the robot sank into walls. With it, a push into a wall sinks
  0.7 mm, as wheeled does;
* ``step_scale`` 0.919 and ``turn_scale`` 0.931: a chain of three forward
  steps from rest covers 5.72 cm wheeled (1.91 cm a step) and a chain of three
  15-degree turns 43.5 degrees (14.5 a turn); these scales make the planar
  chains the same length (:func:`mkalpha_mj.mjcf.planar_calibration.calibrated`
  finds them for any other setting).
"""

from __future__ import annotations

import math

import mujoco

from mkalpha_mj.world.config import PlanarConfig
from mkalpha_mj.world.layout import SensorLayout

__all__ = [
    "PLANAR_JOINTS",
    "add_planar_robot",
    "planar_increments",
    "set_contact_times",
    "tune_planar_servos",
]

PLANAR_JOINTS = ("root_x", "root_y", "root_yaw")


def planar_increments(planar: PlanarConfig, step_m: float) -> tuple[float, float]:
    """The planar primitives' target increments: ``(step, per_deg)``, a forward or backward step
    moving the (x, y) target by ``step`` metres along the heading, a turn of ``a`` drawn degrees
    moving the yaw target by ``a * per_deg`` radians (the engine, the task and the batch backend
    all drive the chassis with these)."""
    return planar.step_scale * step_m, planar.turn_scale * math.pi / 180.0


def add_planar_robot(
    spec: mujoco.MjSpec, layout: SensorLayout, robot: object, planar: PlanarConfig
) -> mujoco.MjsBody:
    """Add the planar chassis (joints, servos; no wheels or casters) to ``spec``.

    The shell, bumper, sensors, camera and contact sensor are added by the
    caller (:func:`mkalpha_mj.mjcf.builder._add_robot`) exactly as for the wheeled model,
    on the body this returns.
    """
    root = spec.worldbody.add_body(name="mkalpha", pos=[0.0, 0.0, 0.0], childclass="mkalpha")
    for name, kind, axis in (
        (PLANAR_JOINTS[0], mujoco.mjtJoint.mjJNT_SLIDE, [1.0, 0.0, 0.0]),
        (PLANAR_JOINTS[1], mujoco.mjtJoint.mjJNT_SLIDE, [0.0, 1.0, 0.0]),
        (PLANAR_JOINTS[2], mujoco.mjtJoint.mjJNT_HINGE, [0.0, 0.0, 1.0]),
    ):
        root.add_joint(name=name, type=kind, axis=axis)
    for name in PLANAR_JOINTS:
        act = spec.add_actuator(name=f"{name}_servo", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=1.0, kv=1.0)  # the gains are set by tune_planar_servos
        act.ctrllimited = 0
        act.forcelimited = 0  # a clamped servo's damping is integrated as if unclamped: it chatters
    if planar.lateral_damping > 0:
        root.add_site(name="mkalpha_centre", pos=[0.0, 0.0, 0.0], group=5)
        grip = spec.add_actuator(
            name="lateral_grip", target="mkalpha_centre", trntype=mujoco.mjtTrn.mjTRN_SITE
        )
        grip.gear = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
        grip.set_to_velocity(kv=planar.lateral_damping)
        grip.ctrllimited = 0
        grip.forcelimited = 0
    return root


def tune_planar_servos(spec: mujoco.MjSpec, planar: PlanarConfig) -> None:
    """Set the servo gains for the chassis' compiled inertia: critically damped at ``omega``.

    The inertia of each joint is its diagonal entry of the joint-space mass
    matrix at ``qpos0`` (``dof_M0``: the robot's mass for x and y, its yaw
    inertia about the joint axis for yaw).
    """
    model = spec.compile()
    w, z = planar.omega, planar.damping_ratio
    for name in PLANAR_JOINTS:
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        m = float(model.dof_M0[model.jnt_dofadr[joint]])
        act = spec.actuator(f"{name}_servo")
        if planar.timeconst_s > 0:
            act.set_to_position(kp=m * w * w, kv=2.0 * z * m * w, timeconst=planar.timeconst_s)
        else:
            act.set_to_position(kp=m * w * w, kv=2.0 * z * m * w)


def set_contact_times(spec: mujoco.MjSpec, planar: PlanarConfig, bumper: str = "bumper") -> None:
    """The bumper's contacts at ``contact_timeconst_s``; every other contact as MuJoCo's safety
    clamp would make it.

    ``mjDSBL_REFSAFE`` lets the bumper's time constant be shorter than twice the step; it is a
    global flag, so every other colliding geom (floor, walls, obstacles, loose objects) gets
    the clamp's value, twice the timestep, written out: loose objects resting on the floor
    at MuJoCo's default 20 ms, a step of 50 ms, would otherwise blow up.
    """
    if planar.contact_timeconst_s <= 0:
        return
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_REFSAFE
    floor = 2.0 * planar.timestep_s
    for geom in spec.geoms:
        if geom.name == bumper:
            geom.solref = [planar.contact_timeconst_s, 1.0]
            geom.solmix = 1e6  # the bumper's solref rules its contacts
        elif geom.contype or geom.conaffinity:
            geom.solref = [max(float(geom.solref[0]), floor), float(geom.solref[1])]
