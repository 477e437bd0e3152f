"""Progress on stderr for the command line, through tqdm.

The library reports progress as one line of text per update (``progress(text)``
callbacks, e.g. ``"evolve gp: 1200/50000 evaluations, best 312.00, ..."``). A
:class:`ProgressPrinter` turns the first ``done/total`` count of each line into
a tqdm bar, so a terminal shows the rate and the time left beside the text; a
change of the text before the count (a new phase) starts a new bar. Where
stderr is not a terminal (a log file, CI) it writes a plain line at most every
``interval_s`` seconds, with the same meter, plus each phase's first and last
update and every line without a count. Disabled (``-q``), it writes nothing.

The meter's unit is the word after the count (``1200/50000 evaluations``) or, without one,
the word before it (``minute 3/60``: minutes); its rate counts only the work done since the
phase's first update (a first update at 60 of 1000 says nothing of a rate: ``?``), and the
time left follows from that rate.
"""

from __future__ import annotations

import re
import sys
import time
from typing import Any, TextIO

from tqdm import tqdm

__all__ = ["ProgressPrinter", "meter"]

_COUNT = re.compile(r"(?:([A-Za-z]+) )?(\d+)/(\d+)(?: ([A-Za-z]+))?")


class ProgressPrinter:
    """A ``progress(text)`` callback that shows tqdm meters on stderr.

    Args:
        enabled: False writes nothing (``--quiet``).
        stream: Where to write (stderr by default).
        interval_s: When ``stream`` is not a terminal, the least time between two lines of
            one phase.
        tty: Force terminal (True) or line (False) mode; by default ``stream.isatty()``.
    """

    def __init__(
        self,
        enabled: bool = True,
        stream: TextIO | None = None,
        interval_s: float = 5.0,
        tty: bool | None = None,
    ) -> None:
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.interval_s = interval_s
        self.tty = self.stream.isatty() if tty is None else tty
        self._bar: Any = None
        self._phase: str | None = None
        self._start = 0.0
        self._first = 0
        self._last_line = -1e18

    def __call__(self, text: str) -> None:
        if not self.enabled:
            return
        match = _COUNT.search(text)
        if match is None:
            self._write(text)
            return
        done, total = int(match[2]), int(match[3])
        unit = _unit(match[1], match[4])
        phase = text[: match.start(2)]
        new_phase = phase != self._phase
        now = time.monotonic()
        if new_phase:
            self.close()
            self._phase = phase
            self._start = now
            self._first = done
        if self.tty:
            if self._bar is None:
                self._bar = tqdm(
                    total=total,
                    initial=done,  # the rate counts from here
                    unit=f" {unit}",
                    file=self.stream,
                    dynamic_ncols=True,
                    leave=True,
                    bar_format=_BAR,
                )
            self._bar.total = total
            self._bar.set_description_str(text, refresh=False)
            self._bar.update(done - self._bar.n)
            return
        if new_phase or done >= total or now - self._last_line >= self.interval_s:
            self._last_line = now
            self._write(f"{text} [{meter(done, total, self._first, now - self._start, unit)}]")

    def _write(self, text: str) -> None:
        if self._bar is not None:
            self._bar.write(text, file=self.stream)
        else:
            self.stream.write(text + "\n")
            self.stream.flush()

    def close(self) -> None:
        """End the current bar (its last state stays on the terminal)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        self._phase = None

    def __enter__(self) -> ProgressPrinter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_BAR = "{desc} {percentage:3.0f}%|{bar:20}| [{elapsed}<{remaining}, {rate_fmt}]"
_PLURAL = {"minute": "minutes", "generation": "generations", "cell": "cells", "evaluation": "evaluations"}


def _unit(before: str | None, after: str | None) -> str:
    """The counted thing: the word after the count, else the word before it (as a plural)."""
    word = (after or before or "items").lower()
    return _PLURAL.get(word, word)


def meter(done: int, total: int, first: int, elapsed_s: float, unit: str) -> str:
    """A piped line's meter: percentage, count and unit, time since the phase began, the rate
    of the work done since then (``first`` was its count at the start; ``?`` before any), and
    the time left at that rate.

    >>> meter(60, 1000, 60, 0.0, "evaluations")
    '  6% 60/1000 evaluations, 00:00 elapsed, ? evaluations/s'
    >>> meter(300, 1000, 60, 12.0, "evaluations")
    ' 30% 300/1000 evaluations, 00:12 elapsed, 20.0 evaluations/s, 00:35 left'
    """
    share = 100.0 * done / total if total else 100.0
    text = f"{share:3.0f}% {done}/{total} {unit}, {_clock(elapsed_s)} elapsed"
    if done <= first or elapsed_s <= 0:
        return f"{text}, ? {unit}/s"
    rate = (done - first) / elapsed_s
    shown = f"{rate:.3g}" if rate < 100 else f"{rate:.0f}"
    if "." not in shown and "e" not in shown and rate < 100:
        shown += ".0"
    text = f"{text}, {shown} {unit}/s"
    if done < total:
        text += f", {_clock((total - done) / rate)} left"
    return text


def _clock(seconds: float) -> str:
    """``MM:SS``, or ``H:MM:SS`` from an hour."""
    s = round(seconds)
    h, rest = divmod(s, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60:02d}:{rest % 60:02d}"
