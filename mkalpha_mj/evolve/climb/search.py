"""A ceiling for the controller searches: hill climbing over command tables (docs/decisions.md D12.1).

Every controller of a layout with N sensors is a table of 2^N commands (4^(2^N)
tables in all). This non-evolutionary optimiser climbs that space directly:
**first-improvement hill climbing** over the one-entry changes of a table
(each of the 2^N entries to each of the 3 other commands), with **restarts**,
on the same training episodes and exact fitness cache as a GP run of the same
seed (``episode_seeds(seed, "fitness", 0, runs)``), so its best says how far the
GP or NN best of that run is from a table the landscape holds.

* **Order.** Each scan of a table's neighbours visits them in a fresh random
  order from the climb's own stream (``SeedSequence(seed)``, first child); the
  first neighbour that scores strictly better becomes the current table. The
  neighbour that leads straight back to the previous table is known to be worse
  and is not scored.
* **Batches.** Neighbours are scored ``batch_size`` at a time (so a batch can run
  in parallel); within a batch the first improvement in scan order wins, and the
  whole batch counts. ``batch_size=1`` is the textbook algorithm. The batch size is
  a config value, never the worker count, so results do not depend on the machine.
* **Restarts.** A climb ends at a *local optimum* (a full scan found no better
  neighbour) or when the budget runs out. The next climb starts from the next
  given start (the hand-written reactive rule, GP/NN bests...), then from
  uniform random tables (the second child stream) until the budget is spent.
* **Budget.** Counted as the GP counts: one evaluation = one table scored on the
  training episodes, whether the cache serves its episodes or not; scoring a
  start counts too. The search stops at exactly ``evaluations`` (or earlier, with
  ``random_starts=False``, once every given start has reached its optimum).

The result is the best table, its training fitness, the history (evaluations ->
best), every climb (start, end, evaluations, local optimum or not), and whether
the best table's climb reached a local optimum (no one-entry change improves).
The search checkpoints between batches (generator states, the scan under way and
the fitness cache's journal length), and a resumed climb ends exactly as an
uninterrupted one.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from mkalpha_mj.controllers.table import N_COMMANDS, validate_table
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evolve.loop.files import (
    DECODE_ERRORS,
    CheckpointError,
    count_field,
    fingerprint_digest,
    fitness_value,
    read_checkpoint,
    write_checkpoint,
)
from mkalpha_mj.util.safe_io import short
from mkalpha_mj.world.seeding import check_seed, split_streams

__all__ = [
    "Climb",
    "ClimbResult",
    "hill_climb",
    "neighbours",
]

CLIMB_CHECKPOINT_FORMAT = "mkalpha-climb-checkpoint/2"
"""Version 2 added the content digest (:func:`mkalpha_mj.evolve.loop.files.content_digest`)
and range checks of every saved value: an edited checkpoint is refused."""


@dataclass(frozen=True)
class Climb:
    """One climb, from a start to where it stopped.

    Attributes:
        start: What it started from (``hand_reactive``, a file name, ``random_3``...).
        start_table: The starting table.
        start_fitness: Its training fitness.
        table: Where the climb ended.
        fitness: That table's training fitness.
        moves: Improving one-entry changes made.
        evaluations: Tables this climb scored (its start included).
        local_optimum: Whether it ended on a full scan without improvement.
    """

    start: str
    start_table: tuple[int, ...]
    start_fitness: float
    table: tuple[int, ...]
    fitness: float
    moves: int
    evaluations: int
    local_optimum: bool


@dataclass
class ClimbResult:
    """The outcome of :func:`hill_climb`.

    Attributes:
        table: The best table found.
        fitness: Its training fitness.
        local_optimum: Whether its climb verified that no one-entry change improves it.
        history: ``{"evaluations", "best_fitness"}`` at every new best.
        climbs: Every climb, in order.
        evaluations: Tables scored in all.
        episodes_cached: Episodes the fitness cache served.
        episodes_simulated: Episodes simulated.
    """

    table: tuple[int, ...]
    fitness: float
    local_optimum: bool
    history: list[dict[str, Any]]
    climbs: list[Climb]
    evaluations: int
    episodes_cached: int = 0
    episodes_simulated: int = 0


def neighbours(table: Sequence[int]) -> list[tuple[int, int]]:
    """Every one-entry change of ``table`` as (entry, new command), entry-major."""
    return [(i, c) for i in range(len(table)) for c in range(N_COMMANDS) if c != table[i]]


class _Climber:
    """The search as a state machine of batches, so that it can be checkpointed between any two.

    ``step`` does one thing: score the next start, or score one batch of the
    current scan. Everything it needs lives in plain attributes (JSON-ready through
    :meth:`to_json`), generator states included.
    """

    def __init__(
        self,
        evaluator: Evaluator,
        seeds: Sequence[int],
        starts: Sequence[tuple[str, tuple[int, ...]]],
        budget: int,
        seed: int,
        batch_size: int,
        random_starts: bool,
    ) -> None:
        self.evaluator = evaluator
        self.seeds = tuple(seeds)
        self.starts = list(starts)
        self.budget = budget
        self.batch_size = batch_size
        self.random_starts = random_starts
        self.n_entries = 1 << evaluator.scene.sensor_layout.n_sensors
        self.order_rng, self.start_rng = split_streams(seed, 2)
        self.used = self.cached = self.simulated = 0
        self.next_start = self.n_random = 0
        self.best_table: tuple[int, ...] | None = None
        self.best_fitness = -math.inf
        self.best_optimum = False
        self.history: list[dict[str, Any]] = []
        self.climbs: list[Climb] = []
        self.climb: dict[str, Any] | None = None  # the climb under way
        self.exhausted = False  # no start left (random_starts off)

    @property
    def done(self) -> bool:
        return self.used >= self.budget or self.exhausted

    def _score(self, tables: Sequence[tuple[int, ...]]) -> list[float]:
        before = self.evaluator.timing.episodes_simulated
        scored = self.evaluator.fitness(tables, self.seeds)
        self.used += len(tables)
        self.cached += sum(self.evaluator.last_cached)
        self.simulated += self.evaluator.timing.episodes_simulated - before
        return [fit for fit, _ in scored]

    def _note(self, table: tuple[int, ...], fit: float) -> bool:
        if fit > self.best_fitness:
            self.best_table, self.best_fitness = table, fit
            self.history.append({"evaluations": self.used, "best_fitness": fit})
            return True
        return False

    def step(self) -> None:
        """Score the next start, or the next batch of the current scan."""
        if self.climb is None:
            self._begin()
            return
        c = self.climb
        if c["order"] is None:  # a new scan of the current table's neighbours
            c["options"] = [m for m in neighbours(c["current"]) if m != c["back"]]
            c["order"] = [int(j) for j in self.order_rng.permutation(len(c["options"]))]
            c["pos"] = 0
        pos = c["pos"]
        chunk = [
            c["options"][j] for j in c["order"][pos : pos + min(self.batch_size, self.budget - self.used)]
        ]
        current = c["current"]
        tables = [_changed(current, i, cmd) for i, cmd in chunk]
        for (i, _cmd), table, fit in zip(chunk, tables, self._score(tables), strict=True):
            if fit > c["current_fitness"]:  # first improvement in scan order
                c.update(back=(i, current[i]), current=table, current_fitness=fit, moves=c["moves"] + 1)
                c["best_here"] = self._note(table, fit) or c["best_here"]
                c["order"] = None
                return
        c["pos"] = pos + len(chunk)
        if c["pos"] >= len(c["order"]):
            self._finish(optimum=True)

    def _begin(self) -> None:
        if self.next_start < len(self.starts):
            label, start = self.starts[self.next_start]
            self.next_start += 1
        elif self.random_starts:
            label = f"random_{self.n_random}"
            start = tuple(int(x) for x in self.start_rng.integers(0, N_COMMANDS, size=self.n_entries))
            self.n_random += 1
        else:
            self.exhausted = True
            return
        used_before = self.used
        (fit,) = self._score([start])
        self.climb = {
            "label": label,
            "start": start,
            "start_fitness": fit,
            "current": start,
            "current_fitness": fit,
            "moves": 0,
            "back": None,  # the change that leads straight back to the previous table
            "used_before": used_before,
            "best_here": self._note(start, fit),
            "options": None,
            "order": None,
            "pos": 0,
        }

    def _finish(self, optimum: bool) -> None:
        c = self.climb
        assert c is not None
        if c["best_here"]:  # this climb found the best so far: it ends on it
            self.best_optimum = optimum
        elif c["current"] == self.best_table and optimum:  # reached again, and verified this time
            self.best_optimum = True
        self.climbs.append(
            Climb(
                c["label"],
                c["start"],
                c["start_fitness"],
                c["current"],
                c["current_fitness"],
                c["moves"],
                self.used - c["used_before"],
                optimum,
            )
        )
        self.climb = None

    def result(self) -> ClimbResult:
        """The outcome; a climb cut off by the budget is closed, not verified."""
        if self.climb is not None:
            self._finish(optimum=False)
        assert self.best_table is not None
        return ClimbResult(
            table=self.best_table,
            fitness=float(self.best_fitness),
            local_optimum=self.best_optimum,
            history=[dict(r) for r in self.history],
            climbs=list(self.climbs),
            evaluations=self.used,
            episodes_cached=self.cached,
            episodes_simulated=self.simulated,
        )

    # ------------------------------------------------------------------ checkpoints
    def to_json(self) -> dict[str, Any]:
        """The whole state, JSON-ready."""
        climb = None
        if self.climb is not None:
            climb = {**self.climb, "start": list(self.climb["start"]), "current": list(self.climb["current"])}
        return {
            "used": self.used,
            "cached": self.cached,
            "simulated": self.simulated,
            "next_start": self.next_start,
            "n_random": self.n_random,
            "best_table": None if self.best_table is None else list(self.best_table),
            "best_fitness": repr(self.best_fitness),
            "best_optimum": self.best_optimum,
            "history": self.history,
            "climbs": [asdict(c) for c in self.climbs],
            "climb": climb,
            "exhausted": self.exhausted,
            "order_rng": self.order_rng.bit_generator.state,
            "start_rng": self.start_rng.bit_generator.state,
        }

    def restore(self, data: dict[str, Any]) -> None:
        """Continue from :meth:`to_json`'s answer, each value checked against its range.

        Raises:
            ValueError: Naming the first value out of its range (a NaN or infinite fitness,
                a count past the budget, a start that does not exist, a table entry past 3).
        """
        n = self.n_entries

        def tab(x: Any) -> tuple[int, ...]:
            if not isinstance(x, list) or len(x) != n:
                raise ValueError(f"a table of {short(len(x) if isinstance(x, list) else x)} entries, not {n}")
            for v in x:
                if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < N_COMMANDS:
                    raise ValueError(f"table entry {short(v)} is outside 0..{N_COMMANDS - 1}")
            return tuple(x)

        def finite(x: Any, what: str) -> float:
            value = fitness_value(x, what)
            if not math.isfinite(value):
                raise ValueError(f"{what} {short(x)} is not a finite fitness")
            return value

        big = 10**12  # more episodes than any budget simulates
        self.used = count_field(data, "used", 0, self.budget)
        self.cached = count_field(data, "cached", 0, big)
        self.simulated = count_field(data, "simulated", 0, big)
        self.next_start = count_field(data, "next_start", 0, len(self.starts))
        self.n_random = count_field(data, "n_random", 0, self.budget)
        self.best_table = None if data["best_table"] is None else tab(data["best_table"])
        best = data["best_fitness"]
        self.best_fitness = -math.inf if self.best_table is None else finite(best, "best_fitness")
        self.best_optimum = _flag(data["best_optimum"], "best_optimum")
        self.history = []
        for row in data["history"]:
            used = count_field(row, "evaluations", 1, self.used)
            fit = finite(row["best_fitness"], "best_fitness")
            self.history.append({"evaluations": used, "best_fitness": fit})
        self.climbs = []
        for c in data["climbs"]:
            self.climbs.append(
                Climb(
                    start=str(c["start"]),
                    start_table=tab(c["start_table"]),
                    start_fitness=finite(c["start_fitness"], "start_fitness"),
                    table=tab(c["table"]),
                    fitness=finite(c["fitness"], "fitness"),
                    moves=count_field(c, "moves", 0, self.budget),
                    evaluations=count_field(c, "evaluations", 1, self.budget),
                    local_optimum=_flag(c["local_optimum"], "local_optimum"),
                )
            )
        climb = data["climb"]
        if climb is not None:
            climb = dict(climb)
            if not isinstance(climb["label"], str):
                raise ValueError("the climb's label is not text")
            climb["start"], climb["current"] = tab(climb["start"]), tab(climb["current"])
            for key in ("start_fitness", "current_fitness"):
                climb[key] = finite(climb[key], key)
            climb["moves"] = count_field(climb, "moves", 0, self.budget)
            climb["used_before"] = count_field(climb, "used_before", 0, self.used)
            climb["best_here"] = _flag(climb["best_here"], "best_here")
            climb["back"] = None if climb["back"] is None else _move(climb["back"], n)
            if climb["options"] is not None:
                climb["options"] = [_move(m, n) for m in climb["options"]]
                order = climb["order"]
                if order is not None and sorted(order) != list(range(len(climb["options"]))):
                    raise ValueError("the scan order is not a permutation of the options")
                climb["pos"] = count_field(climb, "pos", 0, len(climb["options"]))
            elif climb["order"] is not None:
                raise ValueError("a scan order without options")
        self.climb = climb
        self.exhausted = _flag(data["exhausted"], "exhausted")
        self.order_rng.bit_generator.state = data["order_rng"]
        self.start_rng.bit_generator.state = data["start_rng"]


def _flag(x: Any, what: str) -> bool:
    if not isinstance(x, bool):
        raise ValueError(f"{what} {short(x)} is not true or false")
    return x


def _move(x: Any, n_entries: int) -> tuple[int, int]:
    """A saved one-entry change (entry, command)."""
    if not isinstance(x, list) or len(x) != 2:
        raise ValueError(f"move {short(x)} is not [entry, command]")
    entry, command = x
    for v, hi in ((entry, n_entries), (command, N_COMMANDS)):
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < hi:
            raise ValueError(f"move {short(x)} is out of range")
    return entry, command


def hill_climb(
    evaluator: Evaluator,
    seeds: Sequence[int],
    starts: Sequence[tuple[str, Sequence[int]]],
    evaluations: int,
    seed: int,
    *,
    batch_size: int = 10,
    random_starts: bool = True,
    progress_fn: Callable[[int, float], None] | None = None,
    checkpoint_dir: str | os.PathLike[str] | None = None,
    checkpoint_every: int | None = None,
    resume: bool = False,
    fingerprint: dict[str, Any] | None = None,
) -> ClimbResult:
    """First-improvement hill climbing over one-entry table changes, with restarts.

    Args:
        evaluator: Runs the episodes (its scene fixes the layout), with the exact cache.
        seeds: The training episodes every table is scored on.
        starts: ``(label, table)`` pairs climbed first, in order.
        evaluations: The budget: tables scored in all.
        seed: Root seed of the scan orders and the random starts.
        batch_size: Neighbours scored per batch.
        random_starts: Restart from uniform random tables once ``starts`` are done.
        progress_fn: Called with (evaluations so far, best fitness) after every batch.
        checkpoint_dir: Where ``checkpoint.json`` goes (atomically, every
            ``checkpoint_every`` evaluations, at a batch boundary, and at the end).
        checkpoint_every: Evaluations between checkpoints (``None``: only at the end).
        resume: Continue from the checkpoint in ``checkpoint_dir``; the result is
            that of an uninterrupted run.
        fingerprint: JSON-ready description of the run's settings; a checkpoint made
            under another one (or another seed, budget or starts) is refused.

    Returns:
        The best table and how it was found (see :class:`ClimbResult`).

    Raises:
        ValueError: On a bad table, budget or batch size.
        CheckpointError: On resuming from a missing, corrupt or foreign checkpoint.
    """

    if evaluations < 1 or batch_size < 1:
        raise ValueError(f"evaluations and batch_size must be positive, got {evaluations} and {batch_size}")
    check_seed(seed)
    n_sensors = evaluator.scene.sensor_layout.n_sensors
    queue = [(str(label), validate_table(t, n_sensors)) for label, t in starts]
    if not queue and not random_starts:
        raise ValueError("hill climb needs a start: give starts or allow random_starts")
    climber = _Climber(evaluator, seeds, queue, evaluations, int(seed), batch_size, random_starts)
    material = {
        "format": CLIMB_CHECKPOINT_FORMAT,
        "seed": int(seed),
        "seeds": list(climber.seeds),
        "starts": [[label, list(t)] for label, t in queue],
        "evaluations": evaluations,
        "batch_size": batch_size,
        "random_starts": random_starts,
        "scene": evaluator.scene.key,
        "run": fingerprint or {},
    }
    digest = fingerprint_digest(material)
    ckpt = Path(checkpoint_dir) / "checkpoint.json" if checkpoint_dir is not None else None
    cache = evaluator.cache

    def save() -> None:
        if ckpt is None:
            return
        lines = cache.journal_lines() if cache is not None else 0
        payload = {"format": CLIMB_CHECKPOINT_FORMAT, "fingerprint": digest, "cache_lines": lines}
        write_checkpoint(ckpt, {**payload, "state": climber.to_json()})

    if resume:
        if ckpt is None:
            raise CheckpointError("no climb checkpoint to resume: no checkpoint directory")
        payload = read_checkpoint(ckpt, digest, CLIMB_CHECKPOINT_FORMAT)
        try:
            climber.restore(payload["state"])
            if cache is not None:
                lines = count_field(payload, "cache_lines", 0, 10**12)
                cache.attach_journal(ckpt.parent / "cache.jsonl", keep_lines=lines)
        except DECODE_ERRORS as exc:
            raise CheckpointError(f"checkpoint {ckpt} is corrupt: {short(str(exc), 160)}") from None
    elif ckpt is not None and cache is not None:
        cache.attach_journal(ckpt.parent / "cache.jsonl", keep_lines=0)
    last = climber.used
    while not climber.done:
        climber.step()
        if progress_fn is not None and climber.best_table is not None:
            progress_fn(climber.used, float(climber.best_fitness))
        if checkpoint_every is not None and climber.used // checkpoint_every > last // checkpoint_every:
            save()
            last = climber.used
    result = climber.result()
    save()
    return result


def _changed(table: tuple[int, ...], entry: int, command: int) -> tuple[int, ...]:
    return (*table[:entry], command, *table[entry + 1 :])
