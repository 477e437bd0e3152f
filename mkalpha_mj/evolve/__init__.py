"""Evolutionary searches of the paper: the shared steady-state loop and its problems."""

from mkalpha_mj.evolve.loop.contract import (
    Evaluation,
    Problem,
    Progress,
    RunResult,
    SteadyStateConfig,
)
from mkalpha_mj.evolve.loop.files import CheckpointError
from mkalpha_mj.evolve.loop.steady_state import run

__all__ = [
    "CheckpointError",
    "Evaluation",
    "Problem",
    "Progress",
    "RunResult",
    "SteadyStateConfig",
    "run",
]
