"""Evolutionary searches of the paper: the shared steady-state loop and its problems."""

from mkalpha_mj.evolve.checkpoints import CheckpointError
from mkalpha_mj.evolve.loop_types import (
    Evaluation,
    Problem,
    Progress,
    RunResult,
    SteadyStateConfig,
)
from mkalpha_mj.evolve.steady_state import run

__all__ = [
    "CheckpointError",
    "Evaluation",
    "Problem",
    "Progress",
    "RunResult",
    "SteadyStateConfig",
    "run",
]
