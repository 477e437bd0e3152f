"""Evolutionary searches of the paper: the shared steady-state loop and its problems."""

from mkalpha_mj.evolve.checkpoints import CheckpointError
from mkalpha_mj.evolve.steady_state import (
    Evaluation,
    Problem,
    Progress,
    RunResult,
    SteadyStateConfig,
    run,
)

__all__ = [
    "CheckpointError",
    "Evaluation",
    "Problem",
    "Progress",
    "RunResult",
    "SteadyStateConfig",
    "run",
]
