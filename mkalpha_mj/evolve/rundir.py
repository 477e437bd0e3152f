"""The run directory of every evolution run kind (``gp``, ``nn``, ``codesign``, ``climb``).

One module for what every run kind does with its folder (docs/hardening.md, "Resume"):

* :func:`load_run_config`: read ``config.json`` (at most :data:`CONFIG_MAX_BYTES`) and its
  seed, each failure one :class:`CheckpointError` line;
* :func:`check_resume_options`: refuse run options given with ``--resume`` that differ from
  the saved run's (the seed included), naming the option and the saved value;
* :func:`check_run_outputs`: before the work, every file the run will write checked at its
  final path (a directory named ``history.csv``, an immutable file, ``checkpoint`` as a
  file are refused);
* :func:`open_run`: lock the folder (one process at a time), remove the temporaries a kill
  left, refuse a fresh start over a checkpoint, and continue a run killed before its first
  checkpoint afresh from its ``config.json``;
* :func:`is_finished`: whether a folder holds a finished run (its best and its history).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from mkalpha_mj.evolve.loop.files import DECODE_ERRORS, CheckpointError
from mkalpha_mj.util.lifecycle import lock_directory
from mkalpha_mj.util.safe_io import (
    atomic_write_text,
    check_replaceable,
    clean_leftover_temporaries,
    read_json_file,
    short,
    short_path,
)

__all__ = [
    "CHECKPOINT_DIR",
    "CONFIG_FILE",
    "CONFIG_MAX_BYTES",
    "RUN_FILES",
    "RunStart",
    "check_resume_options",
    "check_run_outputs",
    "checkpoint_file",
    "is_finished",
    "load_run_config",
    "open_run",
    "write_run_config",
]

T = TypeVar("T")

CONFIG_FILE = "config.json"
CONFIG_MAX_BYTES = 1 << 20
"""Largest ``config.json`` read on resume."""
CHECKPOINT_DIR = "checkpoint"
RUN_FILES = (
    "config.json",
    "history.csv",
    "best_controller.json",
    "checkpoint/checkpoint.json",
    "checkpoint/cache.jsonl",
)
"""The files every run kind writes in its folder (a kind may add its own, e.g. ``climbs.csv``)."""


def checkpoint_file(out_dir: str | os.PathLike[str]) -> Path:
    """``<run>/checkpoint/checkpoint.json``."""
    return Path(out_dir) / CHECKPOINT_DIR / "checkpoint.json"


def load_run_config(
    out_dir: str | os.PathLike[str],
    parse: Callable[[dict[str, Any]], T],
    what: str = "run",
    max_bytes: int = CONFIG_MAX_BYTES,
) -> tuple[T, int]:
    """The config (``parse`` of the whole ``config.json`` object) and seed of a run folder.

    Args:
        out_dir: The run directory.
        parse: Makes the run's config from the ``config.json`` object; raises
            ``KeyError``/``TypeError``/``ValueError`` on a foreign or bad one.
        what: The run kind, for messages (``"climb"``).
        max_bytes: The largest ``config.json`` read (a design run's holds its start tables).

    Raises:
        CheckpointError: One line: no ``config.json``, or one that is corrupt or another kind's.
    """
    path = Path(out_dir) / CONFIG_FILE
    if not path.is_file():
        raise CheckpointError(f"no {what} to resume in {short_path(out_dir)} (config.json is missing)")
    try:
        data = read_json_file(path, max_bytes, f"{what} config")
        if not isinstance(data, dict):
            raise ValueError("it is not a JSON object")
        seed = data["seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed {short(seed)} is not a non-negative integer")
        return parse(data), seed
    except DECODE_ERRORS as exc:
        raise CheckpointError(f"{short_path(path)} is corrupt or foreign: {short(str(exc), 160)}") from None


def write_run_config(out_dir: Path, meta: Mapping[str, Any]) -> None:
    """Write ``config.json`` (sorted keys, indented) atomically."""
    text = json.dumps(meta, indent=2, sort_keys=True, default=str) + "\n"
    atomic_write_text(out_dir / CONFIG_FILE, text)


def check_resume_options(
    out_dir: str | os.PathLike[str],
    given: Mapping[str, Any],
    saved: Mapping[str, Any],
    names: Mapping[str, str],
    *,
    normalise: Mapping[str, Callable[[Any], Any]] | None = None,
    hidden: frozenset[str] = frozenset({"relational"}),
) -> None:
    """Refuse run options given with ``--resume`` that differ from the saved run's.

    Args:
        out_dir: The run directory (for the message).
        given: The options the user gave, by key.
        saved: The saved run's values, by the same keys (the seed among them).
        names: Each key's command-line name (``"--seed"``).
        normalise: Per key, the parse that makes a given value comparable (``--layout``'s text).
        hidden: Keys whose given value is shown as ``given`` (a flag).

    Raises:
        ValueError: One line naming the first conflicting option and the saved value.
    """
    for name, value in given.items():
        if normalise and name in normalise:
            value = normalise[name](value)
        if value != saved[name]:
            shown = "given" if name in hidden else short(value)
            raise ValueError(
                f"--resume {short_path(out_dir)}: {names[name]} {shown} conflicts with the saved run's "
                f"{short(saved[name])}; omit it or give the saved value"
            )


def check_run_outputs(out_dir: str | os.PathLike[str], extra: tuple[str, ...] = ()) -> None:
    """Before the work: every file the run writes, at its final path, can be replaced
    (:func:`mkalpha_mj.util.safe_io.check_replaceable`), and ``checkpoint`` is a directory if it exists.

    Raises:
        ValueError: One line naming the first path that cannot be written.
    """
    out = Path(out_dir)
    ckpt = out / CHECKPOINT_DIR
    if ckpt.is_symlink() or (ckpt.exists() and not ckpt.is_dir()):
        raise ValueError(f"cannot write the run's checkpoints: {short_path(ckpt)} is not a directory")
    for name in (*RUN_FILES, *extra):
        check_replaceable(out / name)


def is_finished(out_dir: str | os.PathLike[str]) -> bool:
    """Whether a run folder holds a finished run: its ``best_controller.json`` and ``history.csv``
    (both written only when the run ends) as regular files."""
    out = Path(out_dir)
    return (out / "best_controller.json").is_file() and (out / "history.csv").is_file()


@dataclass(frozen=True)
class RunStart:
    """How a run starts in its folder (:func:`open_run`).

    Attributes:
        resume: A checkpoint is continued.
        afresh: ``--resume`` was asked of a run killed before its first checkpoint: it
            starts again from its ``config.json`` (and ends as an uninterrupted run).
    """

    resume: bool
    afresh: bool


def refuse_existing(out_dir: Path, marker: str | None = None) -> None:
    """A fresh start over a folder that holds a checkpoint (or ``marker``, a file of the run
    folder that only a started run has: a design run's ``config.json``) is refused (one line)."""
    if (checkpoint_file(out_dir) if marker is None else Path(out_dir) / marker).exists():
        raise CheckpointError(
            f"{short_path(out_dir)} already holds a run; use --resume to continue it or choose another --out"
        )


@contextmanager
def open_run(out_dir: Path, resume: bool) -> Iterator[RunStart]:
    """Create and lock the run folder for the block, and say how the run starts.

    Inside the lock: the temporaries a killed write left are removed, a fresh start over a
    checkpoint is refused (another process may have made one since the caller's check), and
    a ``--resume`` with no checkpoint yet starts afresh.

    Raises:
        ValueError: Another process holds the folder (one line).
        CheckpointError: A fresh start over a checkpoint.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    with lock_directory(out_dir):
        clean_leftover_temporaries(out_dir)
        clean_leftover_temporaries(out_dir / CHECKPOINT_DIR)
        has_checkpoint = checkpoint_file(out_dir).exists()
        if not resume:
            refuse_existing(out_dir)
        yield RunStart(resume=resume and has_checkpoint, afresh=resume and not has_checkpoint)
