"""A subscriber that notes every event of a run (mkalpha_mj/evolve/observers.EvolutionObserver)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any


class EventLog:
    """Every call, in order, as ``(event, value)``; the progress lines also in ``lines``."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, Any]] = []
        self.lines: list[str] = []

    def on_start(self, history: Sequence[Mapping[str, Any]]) -> None:
        self.calls.append(("start", list(history)))

    def on_progress(self, text: str) -> None:
        self.calls.append(("progress", text))
        self.lines.append(text)

    def on_generation(self, row: Mapping[str, Any]) -> None:
        self.calls.append(("generation", dict(row)))

    def on_finish(self, best: Any, best_episode: Callable[[], Any] | None) -> None:
        self.calls.append(("finish", (best, best_episode)))

    def close(self) -> None:
        self.calls.append(("close", None))

    def kinds(self, *, progress: bool = False) -> list[str]:
        """The events in order (the progress lines left out unless ``progress``)."""
        return [k for k, _ in self.calls if progress or k != "progress"]

    def rows(self) -> list[dict[str, Any]]:
        """The history rows, in order."""
        return [v for k, v in self.calls if k == "generation"]

    def finish(self) -> tuple[Any, Callable[[], Any] | None]:
        """The arguments of ``on_finish``."""
        (value,) = [v for k, v in self.calls if k == "finish"]
        return value  # type: ignore[no-any-return]
