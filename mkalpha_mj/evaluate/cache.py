"""The exact fitness cache (docs/decisions.md D4.2: memoize fitness by table, layout, arena and seeds).

An episode is a deterministic function of (scene, episode seed, table), and it
consults the table only at the percepts it meets. :class:`FitnessCache` stores,
per (scene, seed), a trie over the percepts in the order the episode first
consulted them: a table that agrees with a stored one on every consulted
percept replays the same episode, so its metrics are returned without
simulating. Nothing approximate is cached.

Why the cache can be exact: an evolution run draws its 10 episode seeds once
from its root seed (``seeding.episode_seeds(root, "fitness", epoch, 10)``) and
every individual is scored on those same 10 episodes (common random numbers).
This is how this project reads the paper's "average of 10 simulation runs"
with a random start (§4): 10 random episodes, random starts, obstacle
placements and noise, fixed per run, so that individuals compete on equal
terms; generalisation is then measured on unseen seeds and arenas.

The cache can journal every new leaf to a JSON-lines file; a resumed evolution
replays the journal up to its checkpoint, so it reports the same hits as an
uninterrupted run. A line is ``[scene key, seed, percepts, commands, metrics]``
plus, since the behaviour counts were recorded (docs/collision-rule.md), a sixth
element ``behaviour``; a five-element line (a journal written before) reads back
with no behaviour counts. The scene key covers the collision rule, so results
under different rules never mix.
"""

from __future__ import annotations

import json
import os
import signal
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mkalpha_mj.sim.episode import BEHAVIOUR_COUNTS, SCALAR_COLUMNS, EpisodeResult
from mkalpha_mj.util.safe_io import atomic_path, parse_json, short

__all__ = ["FitnessCache"]

MAX_JOURNAL_LINE = 1 << 20
"""Longest journal line read back (an episode of 100,000 decisions is far shorter)."""
_KILL_HOOK = "MKALPHA_TEST_KILL_IN"
"""Test hook: when this environment variable is ``journal``, the process SIGKILLs itself
inside the journal rewrite (after the kept lines are written, before the rename), so the
kill-resume test hits that window exactly."""
_COUNT_FIELDS = frozenset(
    {"area_cells", "collisions", "critical_decisions", "encountered_cases", "decisions"}
)


def _is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _journal_entry(entry: Any, n_percepts: int) -> tuple[str, int, list[int], EpisodeResult]:
    """One journal line as (scene key, seed, a table with the consulted entries, result).

    Raises:
        ValueError: Naming the first field out of its range.
    """
    if not isinstance(entry, list) or len(entry) not in (5, 6):
        raise ValueError("not a [scene, seed, percepts, commands, metrics(, behaviour)] list")
    key, seed, percepts, commands, fields = entry[:5]
    behaviour = entry[5] if len(entry) == 6 else []
    if (
        not isinstance(behaviour, list)
        or len(behaviour) not in (0, len(BEHAVIOUR_COUNTS))
        or not all(_is_int(v) and v >= 0 for v in behaviour)
    ):
        raise ValueError(f"behaviour must be a list of {len(BEHAVIOUR_COUNTS)} non-negative integers")
    if not isinstance(key, str) or not _is_int(seed) or seed < 0:
        raise ValueError("bad scene key or seed")
    if not isinstance(percepts, list) or not isinstance(commands, list) or len(percepts) != len(commands):
        raise ValueError("percepts and commands must be lists of one length")
    table = [0] * max(n_percepts, 1)
    for percept, command in zip(percepts, commands, strict=True):
        if not _is_int(percept) or not 0 <= percept < n_percepts:
            raise ValueError(f"percept {short(percept)} is outside 0..{n_percepts - 1}")
        if not _is_int(command) or not 0 <= command <= 3:
            raise ValueError(f"command {short(command)} is outside 0..3")
        table[percept] = command
    names = ("seed", *SCALAR_COLUMNS)
    if not isinstance(fields, list) or len(fields) != len(names):
        raise ValueError(f"metrics must be a list of {len(names)} values")
    if fields[0] != seed:
        raise ValueError("the metrics' seed differs from the line's")
    for name, value in zip(names, fields, strict=True):
        if name == "failed":
            if not isinstance(value, bool):
                raise ValueError(f"failed = {short(value)} is not true or false")
        elif name in _COUNT_FIELDS or name == "seed":
            if not _is_int(value) or value < 0:
                raise ValueError(f"{name} = {short(value)} is not a non-negative integer")
        elif isinstance(value, bool) or not isinstance(value, (int, float)) or value != value:
            raise ValueError(f"{name} = {short(value)} is not a number")
        elif name == "area_m2" and not 0 <= value < float("inf"):
            raise ValueError(f"area_m2 = {short(value)} is not a non-negative area")
    result = EpisodeResult(
        **dict(zip(names, fields, strict=True)), consulted=tuple(percepts), behaviour=tuple(behaviour)
    )
    return key, seed, table, result


class FitnessCache:
    """Exact memo of episode results, keyed by (scene, seed) and the consulted table entries.

    Per (scene key, episode seed) the cache holds a trie: each inner node names
    the percept the episode consults next, its children are keyed by the
    command the table gives there, and a leaf holds the :class:`EpisodeResult`.
    Looking a table up walks the trie by ``table[percept]``; reaching a leaf
    means the table agrees with a simulated one on every percept that episode
    consulted, in order, so the episode would replay identically.
    """

    def __init__(self, max_leaves: int = 2_000_000) -> None:
        self._roots: dict[tuple[str, int], list[Any]] = {}
        self.max_leaves = max_leaves
        self.leaves = 0
        self.lookups = 0
        self.hits = 0
        self._journal: Any = None
        self._journal_lines = 0

    # ----------------------------------------------------------------- journal
    def attach_journal(
        self, path: str | os.PathLike[str], keep_lines: int = 0, n_percepts: int = 256
    ) -> None:
        """Log every new leaf to ``path`` (JSON lines), first replaying its first ``keep_lines``.

        A resumed evolution replays the journal up to the length its checkpoint
        recorded (dropping anything written after it), so its cache, and the hit
        counts it reports, are exactly those of an uninterrupted run. Every kept
        line is validated first (percepts in ``0..n_percepts-1``, commands 0..3,
        counts non-negative, a consistent trie), and only then is the file
        rewritten: a refused journal is left as it was.

        Raises:
            ValueError: One line naming the journal and its first bad line.
        """
        p = Path(path)
        kept: list[str] = []
        if isinstance(keep_lines, bool) or not isinstance(keep_lines, int) or keep_lines < 0:
            raise ValueError(f"fitness cache journal length {short(keep_lines)} is not a count")
        if keep_lines:
            if not p.is_file():
                raise ValueError(f"fitness cache journal {p} is missing")
            with p.open("rb") as fh:
                for _ in range(keep_lines):
                    raw = fh.readline(MAX_JOURNAL_LINE + 1)
                    if len(raw) > MAX_JOURNAL_LINE:
                        raise ValueError(f"fitness cache journal {p} has a line over {MAX_JOURNAL_LINE} B")
                    if not raw.endswith(b"\n"):
                        raise ValueError(f"fitness cache journal {p} is shorter than its checkpoint")
                    try:
                        kept.append(raw.decode("utf-8"))
                    except UnicodeDecodeError:
                        raise ValueError(f"fitness cache journal {p} is not UTF-8 text") from None
            for number, line in enumerate(kept, start=1):
                try:
                    key, seed, table, result = _journal_entry(parse_json(line, "line"), n_percepts)
                    self._insert(key, seed, table, result)
                except (ValueError, RuntimeError) as exc:
                    raise ValueError(f"fitness cache journal {p}, line {number}: {exc}") from None
        p.parent.mkdir(parents=True, exist_ok=True)
        # the kept lines go to a temporary file, synced, then renamed onto the journal: a kill
        # at any instant leaves the old journal or the new one, never a truncated one
        # (docs/hardening.md, "Resume")
        with atomic_path(p) as tmp, open(tmp, "w", encoding="utf-8") as fh:
            fh.writelines(kept)
            fh.flush()
            if os.environ.get(_KILL_HOOK) == "journal":  # the kill-resume test's window
                os.kill(os.getpid(), signal.SIGKILL)
            os.fsync(fh.fileno())
        self._journal = p.open("a", encoding="utf-8")
        self._journal_lines = len(kept)

    def journal_lines(self) -> int:
        """Flush the journal to disk and say how many lines it holds."""
        if self._journal is not None:
            self._journal.flush()
            os.fsync(self._journal.fileno())
        return self._journal_lines

    def close(self) -> None:
        """Close the journal."""
        if self._journal is not None:
            self._journal.close()
            self._journal = None

    def get(self, scene_key: str, seed: int, table: Sequence[int]) -> EpisodeResult | None:
        """The cached result of this table's episode, or ``None``."""
        self.lookups += 1
        node = self._roots.get((scene_key, seed))
        while node is not None:
            if node[0] == -1:
                self.hits += 1
                result: EpisodeResult = node[1]
                return result
            node = node[1].get(table[node[0]])
        return None

    def put(self, scene_key: str, seed: int, table: Sequence[int], result: EpisodeResult) -> None:
        """Store a simulated result under the table entries its episode consulted."""
        if self.leaves >= self.max_leaves:
            return
        if self._insert(scene_key, seed, table, result) and self._journal is not None:
            fields = [getattr(result, k) for k in ("seed", *SCALAR_COLUMNS)]
            commands = [int(table[p]) for p in result.consulted]
            line = [scene_key, seed, list(result.consulted), commands, fields, list(result.behaviour)]
            self._journal.write(json.dumps(line) + "\n")
            self._journal_lines += 1

    def _insert(self, scene_key: str, seed: int, table: Sequence[int], result: EpisodeResult) -> bool:
        """Add a leaf; say whether it was new."""
        key = (scene_key, seed)
        path = result.consulted
        if not path:
            new = key not in self._roots
            self._roots[key] = [-1, result]
            self.leaves += int(new)
            return new
        node = self._roots.get(key)
        if node is None:
            node = [path[0], {}]
            self._roots[key] = node
        for i, percept in enumerate(path):
            if node[0] != percept:  # the episode is deterministic: only a bad journal does this
                raise RuntimeError("fitness cache: non-deterministic episode detected")
            children: dict[int, list[Any]] = node[1]
            command = table[percept]
            nxt = children.get(command)
            if nxt is None:
                nxt = [path[i + 1], {}] if i + 1 < len(path) else [-1, result]
                children[command] = nxt
                if nxt[0] == -1:
                    self.leaves += 1
                    return True
            node = nxt
        return False

    @property
    def hit_rate(self) -> float:
        """Hits over lookups (episodes)."""
        return self.hits / self.lookups if self.lookups else 0.0
