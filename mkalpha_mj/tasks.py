"""The dm-control suite of the study, at its public name (``from mkalpha_mj import tasks``):
the task in :mod:`mkalpha_mj.sim.task`, the suite's names and ``load`` in
:mod:`mkalpha_mj.sim.suite`."""

from mkalpha_mj.sim.suite import DOMAIN, SUITE, load, suite_scene
from mkalpha_mj.sim.task import Explore, Physics, explore, make_physics, run_table

__all__ = [
    "DOMAIN",
    "SUITE",
    "Explore",
    "Physics",
    "explore",
    "load",
    "make_physics",
    "run_table",
    "suite_scene",
]
