"""Progress on stderr for the command line, through tqdm.

The library reports progress as one line of text per update (``progress(text)``
callbacks, e.g. ``"evolve gp: 1200/50000 evaluations, best 312.00, ..."``). A
:class:`ProgressPrinter` turns the first ``done/total`` count of each line into
a tqdm bar, so a terminal shows the rate and the time left beside the text; a
change of the text before the count (a new phase) starts a new bar. Where
stderr is not a terminal (a log file, CI) it writes a plain line at most every
``interval_s`` seconds, with the same meter, plus each phase's first and last
update and every line without a count. Disabled (``-q``), it writes nothing.
"""

from __future__ import annotations

import re
import sys
import time
from typing import Any, TextIO

from tqdm import tqdm

__all__ = ["ProgressPrinter"]

_COUNT = re.compile(r"(\d+)/(\d+)")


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
        self._last_line = -1e18

    def __call__(self, text: str) -> None:
        if not self.enabled:
            return
        match = _COUNT.search(text)
        if match is None:
            self._write(text)
            return
        done, total = int(match[1]), int(match[2])
        phase = text[: match.start()]
        new_phase = phase != self._phase
        if new_phase:
            self.close()
            self._phase = phase
            self._start = time.monotonic()
        if self.tty:
            if self._bar is None:
                self._bar = tqdm(
                    total=total, file=self.stream, dynamic_ncols=True, leave=True, bar_format=_BAR
                )
            self._bar.total = total
            self._bar.set_description_str(text, refresh=False)
            self._bar.update(done - self._bar.n)
            return
        now = time.monotonic()
        if new_phase or done >= total or now - self._last_line >= self.interval_s:
            self._last_line = now
            meter = tqdm.format_meter(done, total, now - self._start, ncols=0)
            self._write(f"{text} [{meter}]")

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
