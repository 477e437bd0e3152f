"""How a run reports to its subscribers (recording, progress output), knowing none of them.

Every run reports through this one protocol: controller evolution
(:func:`mkalpha_mj.evolve.controllers.run.run_evolution`, ``mkalpha evolve``), the sensor GA
(:func:`mkalpha_mj.evolve.sensors.ga.run_ga`, ``mkalpha ga``) and the on-line evolution
(:func:`mkalpha_mj.evolve.online.evolution.run_online`, ``mkalpha online``). Each takes ``observers``
and a plain ``progress(text)`` callback (a subscriber of the progress lines only), and tells
every observer, in order:

1. :meth:`~EvolutionObserver.on_start`, with the history rows a resumed run already has;
2. :meth:`~EvolutionObserver.on_progress`, a one-line status, any number of times;
3. :meth:`~EvolutionObserver.on_generation`, every history row, in order;
4. :meth:`~EvolutionObserver.on_finish`, once the run's files are written;
5. :meth:`~EvolutionObserver.close`, at the end, also when the run fails after it started.

The rows are the run's curves, one per point of the run's own clock:

* ``evolve``: one per ``log_every`` evaluations (and one at the end), each as it is made;
* ``ga``: one per ``log_every`` evaluations with two columns per variant,
  ``<variant>_best_fitness`` and ``<variant>_mean_fitness``, made once every variant has run;
* ``online``: one per simulated minute (the columns of ``collisions_per_minute.csv``), made
  once the life is over (a minute's area comes from the life's trajectory).

``--record FILE.rrd`` subscribes :class:`mkalpha_mj.recording.RunRecording` to each of them;
the command line's progress printer is the ``progress`` callback. A run holds its
subscribers as one :class:`Observers`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from mkalpha_mj.controllers.files import Controller
    from mkalpha_mj.sim.trace import EpisodeTrace

__all__ = ["EvolutionObserver", "Observers"]


class EvolutionObserver(Protocol):
    """A subscriber of a run (controller evolution, sensor GA, on-line evolution)."""

    def on_start(self, history: Sequence[Mapping[str, Any]]) -> None:
        """The run starts; ``history`` holds the rows made before (a resumed run's), else none."""
        ...

    def on_progress(self, text: str) -> None:
        """One line of status (``"evolve gp: 1200/50000 evaluations, best 312.00, ..."``)."""
        ...

    def on_generation(self, row: Mapping[str, Any]) -> None:
        """One new history row (see the module docstring for each run's rows)."""
        ...

    def on_finish(self, best: Controller | None, best_episode: Callable[[], EpisodeTrace] | None) -> None:
        """The run's results are saved. ``best`` is its best controller and ``best_episode()``
        traces that controller's recorded episode (``trace.trace_recorded_episode``, seed
        ``episode_seed(seed, "record", 0)``); both None for the sensor GA, whose result is a
        layout."""
        ...

    def close(self) -> None:
        """The run is over (also after an error, once :meth:`on_start` was called)."""
        ...


class Observers:
    """A run's subscribers as one: each event goes to every observer in order.

    Args:
        observers: The subscribers.
        progress: A ``progress(text)`` callback, told every :meth:`on_progress` line first.
    """

    def __init__(
        self, observers: Sequence[EvolutionObserver] = (), progress: Callable[[str], None] | None = None
    ) -> None:
        self.observers = tuple(observers)
        self._progress = progress

    def on_start(self, history: Sequence[Mapping[str, Any]]) -> None:
        """Tell each observer that the run starts."""
        for obs in self.observers:
            obs.on_start(history)

    def on_progress(self, text: str) -> None:
        """Give the status line to the ``progress`` callback, then to each observer."""
        if self._progress is not None:
            self._progress(text)
        for obs in self.observers:
            obs.on_progress(text)

    def on_generation(self, row: Mapping[str, Any]) -> None:
        """Give one history row to each observer."""
        for obs in self.observers:
            obs.on_generation(row)

    def on_finish(self, best: Controller | None, best_episode: Callable[[], EpisodeTrace] | None) -> None:
        """Give the saved result to each observer."""
        for obs in self.observers:
            obs.on_finish(best, best_episode)

    def close(self) -> None:
        """Close every observer, even when one fails (the first failure is raised after)."""
        error: BaseException | None = None
        for obs in self.observers:
            try:
                obs.close()
            except BaseException as exc:  # close the rest, then report the first failure
                error = error or exc
        if error is not None:
            raise error
