"""Rerun recordings of evolution runs: fitness curves per generation and the best's episode.

**Evolution files** (``--record FILE.rrd`` of ``mkalpha evolve``, ``ga`` and ``online``,
through :class:`RunRecording`)::

    with EvolutionRecorder("run.rrd", name="gp") as rec:
        for row in history:                 # one row per generation
            rec.log_generation(row)         # every finite number -> evolution/<key>
        rec.log_best_episode(trace)         # a trace.EpisodeTrace of the best controller

Generation rows are logged on the ``generation`` timeline only (the file's
blueprint selects it, so the fitness curves show on opening); the best episode
is logged as above on ``step``/``sim_time``, and its final state (pose, whole
trajectory, collisions, rays) once more at the last generation, so the 3D view
shows it on the ``generation`` timeline too. Select ``step`` to replay it.

Entity paths and timelines of the episode are those of :mod:`mkalpha_mj.recording.episode_log`;
the curves go to ``evolution/<key>`` (Scalars, numeric history columns).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import rerun as rr

from mkalpha_mj.recording.blueprints import EVOLUTION, evolution_blueprint
from mkalpha_mj.recording.episode_log import log_episode
from mkalpha_mj.recording.streams import check_output, close_stream, open_stream
from mkalpha_mj.sim.trace import EpisodeTrace
from mkalpha_mj.util.safe_io import atomic_path

__all__ = ["EvolutionRecorder", "RunRecording"]

_KEY = re.compile(r"[^A-Za-z0-9_]+")
_INDEX_KEYS = frozenset({"generation", "evaluations", "generation_equivalent"})


class _DiscardedError(Exception):
    """Given to the atomic writer so that it removes the temporary file."""


class EvolutionRecorder:
    """Fitness curves of an evolution run and, at the end, an episode of its best controller.

    Usage (see the module docstring)::

        rec = EvolutionRecorder("logs/gp/run.rrd", name="gp")
        rec.log_generation({"generation": 0, "best_fitness": 12.0, "mean_fitness": 3.5})
        rec.log_best_episode(trace)
        rec.close()

    It is also a context manager that closes on exit. The file is complete
    (footer written) only after :meth:`close`.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        name: str = "evolution",
        recording_id: str | None = None,
        live: str | None = None,
    ) -> None:
        """Open ``path`` for writing (its directory must exist); ``name`` titles the recording;
        ``live``, a viewer's gRPC url (:func:`live_url`), receives it too, row by row."""
        self.path = check_output(path)
        # written under a temporary name, renamed onto ``path`` by close(); an error discards it
        self._atomic = atomic_path(self.path)
        tmp = self._atomic.__enter__()
        try:
            self._rec = open_stream(tmp, evolution_blueprint(), recording_id, live)
        except BaseException as exc:
            self._atomic.__exit__(type(exc), exc, exc.__traceback__)
            raise
        self._tmp = tmp
        self._rec.send_recording_name(name)
        self._generation = -1
        self._named: set[str] = set()
        self._closed = False

    def log_generation(self, row: Mapping[str, Any], generation: int | None = None) -> int:
        """Log one history row; return the generation index it was logged at.

        Args:
            row: One row of the run's history: every finite int or float value becomes
                ``evolution/<key>`` (keys made path-safe), except bools and the index
                columns ``generation``, ``evaluations``, ``generation_equivalent``.
            generation: Its index; default ``row["generation"]`` if that is an int,
                else one more than the previous row.

        Raises:
            ValueError: If the recorder is closed or the index does not increase.
        """
        if self._closed:
            raise ValueError(f"evolution recording {self.path} is closed")
        g = generation
        if g is None:
            value = row.get("generation")
            if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
                g = int(value)
            else:
                g = self._generation + 1
        if g <= self._generation:
            raise ValueError(f"generation {g} does not follow generation {self._generation}")
        self._generation = int(g)
        self._rec.set_time("generation", sequence=self._generation)
        for key, value in row.items():
            if key in _INDEX_KEYS:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                continue
            if not math.isfinite(float(value)):
                continue
            path = f"{EVOLUTION}/{_KEY.sub('_', str(key)).strip('_') or 'value'}"
            if path not in self._named:
                self._named.add(path)
                self._rec.log(path, rr.SeriesLines(names=str(key)), static=True)
            self._rec.log(path, rr.Scalars(float(value)))
        self._rec.reset_time()
        return self._generation

    def log_best_episode(self, trace: EpisodeTrace) -> None:
        """Log an episode of the best controller (also at the last generation, final state)."""
        if self._closed:
            raise ValueError(f"evolution recording {self.path} is closed")
        also = {"generation": max(self._generation, 0)}
        log_episode(self._rec, trace, also_at=also)

    def close(self) -> None:
        """Flush and write the file's footer, then rename it into place; further calls do nothing."""
        self._finish(None)

    def discard(self) -> None:
        """End the stream and remove the unfinished file (``path`` stays as it was)."""
        self._finish(_DiscardedError("recording discarded"))

    def _finish(self, exc: BaseException | None) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            close_stream(self._rec, self._tmp, self.path)
        except BaseException as err:
            self._atomic.__exit__(type(err), err, err.__traceback__)
            raise
        if exc is None:
            self._atomic.__exit__(None, None, None)
        else:  # the caller failed: discard the unfinished recording
            self._atomic.__exit__(type(exc), exc, exc.__traceback__)

    def __enter__(self) -> EvolutionRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._finish(exc)


class RunRecording:
    """A run's recording, as a subscriber of the run
    (:class:`mkalpha_mj.evolve.loop.observers.EvolutionObserver`): ``--record FILE.rrd`` of
    ``mkalpha evolve``, ``ga`` and ``online``.

    The path is checked when it is made; the file is opened when the run starts
    (:meth:`on_start`, which logs the rows a resumed run already has), gets each
    history row as it is made (row ``i`` at generation ``i`` where the row names none: the
    GA's and the on-line run's) and at the end an episode of the best controller, if the
    run has one; :meth:`close` renames it into place, or, when nothing was logged (the run
    stopped before its first row), removes it.
    """

    def __init__(self, path: str | Path, *, name: str, live: str | None = None) -> None:
        """``name`` titles the recording; ``live``, a viewer's gRPC url (:func:`live_url`)."""
        self.path = check_output(path)
        self._name = name
        self._live = live
        self._rec: EvolutionRecorder | None = None
        self._logged = False

    def on_start(self, history: Sequence[Mapping[str, Any]]) -> None:
        """Open the file and log the rows made before (a resumed run's)."""
        self._rec = EvolutionRecorder(self.path, name=self._name, live=self._live)
        for row in history:
            self.on_generation(row)

    def on_progress(self, text: str) -> None:
        """Status lines are not recorded."""

    def on_generation(self, row: Mapping[str, Any]) -> None:
        """Log one history row on the ``generation`` timeline."""
        if self._rec is not None:
            self._rec.log_generation(row)
            self._logged = True

    def on_finish(self, best: Any, best_episode: Callable[[], EpisodeTrace] | None) -> None:
        """Log the episode of the best controller (traced only here), if the run has one."""
        if self._rec is not None and best_episode is not None:
            self._rec.log_best_episode(best_episode())
            self._logged = True

    def close(self) -> None:
        """Finish the file, or remove it if nothing was logged; nothing if the run never started."""
        if self._rec is None:
            return
        if self._logged:
            self._rec.close()
        else:
            self._rec.discard()
