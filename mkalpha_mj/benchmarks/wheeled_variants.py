"""What ``mkalpha bench --wheeled-profile`` measures: the scenes, MuJoCo's timers and the physics
options tried (:mod:`mkalpha_mj.benchmarks.wheeled_profile`; docs/decisions.md D5.3)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco

from mkalpha_mj.world.config import RobotConfig

__all__ = ["SCENES", "TIMERS", "Variant", "variants"]

SCENES = ("maze", "box", "complex")
TIMERS = (
    ("step", "mjTIMER_STEP"),
    ("  forward", "mjTIMER_FORWARD"),
    ("    position", "mjTIMER_POSITION"),
    ("      kinematics", "mjTIMER_POS_KINEMATICS"),
    ("      inertia", "mjTIMER_POS_INERTIA"),
    ("      collision", "mjTIMER_POS_COLLISION"),
    ("        broad phase", "mjTIMER_COL_BROAD"),
    ("        narrow phase", "mjTIMER_COL_NARROW"),
    ("      make constraints", "mjTIMER_POS_MAKE"),
    ("      project", "mjTIMER_POS_PROJECT"),
    ("    velocity", "mjTIMER_VELOCITY"),
    ("    actuation", "mjTIMER_ACTUATION"),
    ("    constraint solve", "mjTIMER_CONSTRAINT"),
    ("  advance (integrate)", "mjTIMER_ADVANCE"),
)


@dataclass(frozen=True)
class Variant:
    """One physics option to measure: a robot config and what it changes.

    ``exact_speedups=False`` builds the model as it was before this study (without
    :func:`~mkalpha_mj.mjcf.scene_runtime.exact_speedups`): the reference all ratios are taken against.
    ``opt`` sets ``model.opt`` fields and ``disable`` adds disable flags on the compiled
    model: options tried that no config field offers (they were rejected).
    """

    name: str
    robot: RobotConfig
    note: str
    exact_speedups: bool = True
    opt: tuple[tuple[str, float], ...] = ()
    disable: int = 0


def variants() -> list[Variant]:
    """The model before this study first, then today's default, then each option."""
    base = RobotConfig()
    return [
        Variant("before", base, "the model before docs/decisions.md D5.3 (midphase and islands on)", False),
        Variant("exact", base, "default now: `exact_speedups` (no midphase; no islands with one tree)"),
        Variant(
            "no_warmstart", replace(base, solver_warmstart=False), "`RobotConfig(solver_warmstart=False)`"
        ),
        Variant("sleep", replace(base, sleep=True), "`RobotConfig(sleep=True)`: bodies at rest sleep"),
        Variant(
            "no_warmstart_sleep",
            replace(base, solver_warmstart=False, sleep=True),
            "`RobotConfig(solver_warmstart=False, sleep=True)`",
        ),
        Variant("elliptic", base, "tried: elliptic friction cones (`opt.cone`)", opt=(("cone", 1),)),
        Variant(
            "tolerance_1e-5", base, "tried: solver tolerance 1e-5 (from 1e-8)", opt=(("tolerance", 1e-5),)
        ),
        Variant("pgs", base, "tried: PGS solver (from Newton)", opt=(("solver", 0),)),
        Variant("cg", base, "tried: CG solver (from Newton)", opt=(("solver", 1),)),
        Variant("iterations_1", base, "tried: one Newton iteration a step", opt=(("iterations", 1),)),
        Variant(
            "no_refsafe",
            base,
            "tried: `mjDSBL_REFSAFE` (contact time constant 0.02 s below 2 timesteps)",
            disable=int(mujoco.mjtDisableBit.mjDSBL_REFSAFE),
        ),
    ]
