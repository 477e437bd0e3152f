"""Checkpoint files of the evolutionary searches: their format, digests and validation.

A checkpoint is one JSON object written atomically (:func:`mkalpha_mj.util.safe_io.atomic_write_text`)
under ``<run>/checkpoint/checkpoint.json``. It names its ``format``, carries the
``fingerprint`` of the run that made it (a sha256 over everything that defines the run:
:func:`fingerprint_digest`) and, for the steady-state loop, a ``content_sha256`` over the
rest (:func:`content_digest`), so a checkpoint of another run, or an edited one, is
refused on resume. What the payload holds (populations, generator states) is the
search's business; this module only writes, reads and checks the envelope.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from mkalpha_mj.util.safe_io import atomic_write_text, read_json_file, short

__all__ = [
    "CHECKPOINT_FILE",
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_MAX_BYTES",
    "DECODE_ERRORS",
    "CheckpointError",
    "content_digest",
    "count_field",
    "fingerprint_digest",
    "fitness_value",
    "json_float",
    "read_checkpoint",
    "write_checkpoint",
]

CHECKPOINT_FORMAT = "mkalpha-checkpoint/3"
"""Version 2 added the tournament-selection stream (``select``); version 3 the
``content_sha256`` digest over the rest, so that an edited checkpoint is refused."""
CHECKPOINT_MAX_BYTES = 1 << 30
"""Largest checkpoint file read on resume."""
CHECKPOINT_FILE = "checkpoint.json"
DECODE_ERRORS = (KeyError, TypeError, ValueError, OverflowError, RecursionError, IndexError, AttributeError)
"""What decoding hostile checkpoint data may raise; each becomes one :class:`CheckpointError`."""


class CheckpointError(ValueError):
    """A checkpoint that is missing, corrupt, or made by another run's config."""


def fingerprint_digest(material: Mapping[str, Any]) -> str:
    """sha256 of a run's defining settings (sorted-key JSON, other values as ``str``)."""
    blob = json.dumps(material, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()


def content_digest(payload: Mapping[str, Any]) -> str:
    """sha256 over a checkpoint's content (all but the digest itself), in a canonical
    JSON form that a load reproduces exactly (floats print as their shortest repr)."""
    body = {k: v for k, v in payload.items() if k != "content_sha256"}
    blob = json.dumps(body, sort_keys=True, separators=(",", ":"), default=_json_default)
    return hashlib.sha256(blob.encode()).hexdigest()


def write_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    """Add the content digest to ``payload`` and write it atomically to ``path``."""
    payload["content_sha256"] = content_digest(payload)
    atomic_write_text(path, json.dumps(payload, default=_json_default))


def read_checkpoint(path: Path, digest: str, fmt: str = CHECKPOINT_FORMAT) -> dict[str, Any]:
    """A checkpoint's payload (of format ``fmt``: the loop's :data:`CHECKPOINT_FORMAT` or the
    climb's), once its format, run fingerprint (``digest``) and content digest are checked;
    its fields are the caller's to check.

    Raises:
        CheckpointError: When it is missing, unreadable, of another format or run, or edited.
    """
    if not path.exists():
        raise CheckpointError(f"no checkpoint to resume at {path}")
    try:
        payload = read_json_file(path, CHECKPOINT_MAX_BYTES, "checkpoint")
    except ValueError as exc:
        raise CheckpointError(str(exc)) from None
    if not isinstance(payload, dict) or payload.get("format") != fmt:
        raise CheckpointError(f"{path} is not a {fmt} checkpoint")
    if payload.get("fingerprint") != digest:
        raise CheckpointError(
            f"checkpoint {path} was made by a run with another config or seed; "
            "resume with the same options or start a new --out directory"
        )
    try:
        same = payload.get("content_sha256") == content_digest(payload)
    except (TypeError, ValueError, RecursionError):
        same = False
    if not same:
        raise CheckpointError(f"checkpoint {path} was edited or damaged (its content digest differs)")
    return payload


def json_float(x: float) -> float | str:
    """A fitness as JSON: itself when finite, else its repr (``'-inf'``)."""
    return x if math.isfinite(x) else repr(x)


def count_field(payload: Mapping[str, Any], key: str, lo: int, hi: int) -> int:
    """The integer ``payload[key]``, which must lie in ``lo..hi``."""
    value = payload[key]
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ValueError(f"{key} = {short(value)} is outside {lo}..{hi}")
    return value


def fitness_value(x: Any, what: str) -> float:
    """A saved fitness: a finite number or the worst fitness (``-inf``), nothing else."""
    if isinstance(x, bool) or not isinstance(x, (int, float, str)):
        raise ValueError(f"{what} {short(x)} is not a number")
    value = float(x)
    if math.isnan(value) or value == math.inf:
        raise ValueError(f"{what} {short(x)} is not a fitness")
    return value


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
