"""How an evolution run reports to its subscribers (recording, progress, files), knowing none of them.

:func:`mkalpha_mj.evolve.controller_run.run_evolution` takes ``observers``; each gets, in
order, :meth:`~EvolutionObserver.on_start` (with the history rows a resumed run already
has), :meth:`~EvolutionObserver.on_generation` for every new history row as it is made,
:meth:`~EvolutionObserver.on_finish` once the best controller is saved, and
:meth:`~EvolutionObserver.close` at the end, also when the run fails after it started.
``mkalpha evolve --record FILE.rrd`` subscribes :class:`mkalpha_mj.recording.RunRecording`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from mkalpha_mj.controllers.files import Controller
    from mkalpha_mj.trace import EpisodeTrace

__all__ = ["EvolutionObserver"]


class EvolutionObserver(Protocol):
    """A subscriber of an evolution run."""

    def on_start(self, history: Sequence[Mapping[str, Any]]) -> None:
        """The run starts; ``history`` holds the rows made before (a resumed run's), else none."""
        ...

    def on_generation(self, row: Mapping[str, Any]) -> None:
        """One new history row (one per ``log_every`` evaluations, and one at the end)."""
        ...

    def on_finish(self, best: Controller, best_episode: Callable[[], EpisodeTrace]) -> None:
        """The best controller, saved; ``best_episode()`` traces its recorded episode
        (``trace.trace_recorded_episode`` in the run's scene, seed ``episode_seed(seed, "record", 0)``)."""
        ...

    def close(self) -> None:
        """The run is over (also after an error, once :meth:`on_start` was called)."""
        ...
