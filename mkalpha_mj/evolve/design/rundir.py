"""The run directory of ``mkalpha design``: its config, its lock and its journal of finished work.

All of the design run's directory handling is here, so that it can move onto a shared
run-directory module in one place (docs/ceiling-and-design.md, "Resuming"):

* ``config.json``: ``{"format", "config", "seed", "starts", "fingerprint", "version"}``,
  written once when the run starts (the fingerprint is
  :func:`mkalpha_mj.evolve.loop.files.fingerprint_digest` of config, seed and starts);
* ``journal.jsonl``: one JSON object per finished job (a layout's round, a finalist's
  search, a confirmation), each carrying the fingerprint, flushed and synced as written.
  A line cut short by a kill is dropped on resume (the journal is rewritten without it
  first), and its job is done again: every job is a pure function of the config, the
  seed and the jobs before it, so the run ends exactly as an uninterrupted one;
* the directory is locked (:func:`mkalpha_mj.util.lifecycle.lock_directory`) while a run works in it.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TextIO

from mkalpha_mj.evolve import rundir
from mkalpha_mj.evolve.loop.files import fingerprint_digest
from mkalpha_mj.util.lifecycle import lock_directory
from mkalpha_mj.util.safe_io import atomic_write_text

__all__ = ["DESIGN_FORMAT", "DesignDir"]

DESIGN_FORMAT = "mkalpha-design/1"
_CONFIG_MAX_BYTES = 1 << 24
_JOURNAL = "journal.jsonl"


class DesignDir:
    """A design run's directory.

    Args:
        path: The directory.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.fingerprint = ""
        self._journal: TextIO | None = None

    # ----------------------------------------------------------------- config
    def create(
        self, config_json: dict[str, Any], seed: int, starts: dict[str, list[Any]], version: str
    ) -> None:
        """Write ``config.json`` of a new run.

        Raises:
            CheckpointError: If the directory already holds a run.
        """
        rundir.refuse_existing(self.path, rundir.CONFIG_FILE)
        self.path.mkdir(parents=True, exist_ok=True)
        material = {"config": config_json, "seed": int(seed), "starts": starts}
        self.fingerprint = fingerprint_digest(material)
        meta = {"format": DESIGN_FORMAT, **material, "fingerprint": self.fingerprint, "version": version}
        rundir.write_run_config(self.path, meta)

    def load(self) -> dict[str, Any]:
        """``config.json`` of an existing run, its fingerprint checked.

        Raises:
            CheckpointError: If it is missing, corrupt or not a design run's.
        """

        def parse(meta: dict[str, Any]) -> dict[str, Any]:
            if meta.get("format") != DESIGN_FORMAT:
                raise ValueError("not a design run's config.json")
            material = {"config": meta["config"], "seed": meta["seed"], "starts": meta["starts"]}
            if fingerprint_digest(material) != meta["fingerprint"]:
                raise ValueError("its fingerprint does not match its content (edited?)")
            return meta

        meta, _ = rundir.load_run_config(self.path, parse, "design run", _CONFIG_MAX_BYTES)
        self.fingerprint = str(meta["fingerprint"])
        return meta

    # ---------------------------------------------------------------- journal
    def read_journal(self) -> dict[str, dict[str, Any]]:
        """The finished jobs by key; the journal is rewritten without any torn or foreign line."""
        path = self.path / _JOURNAL
        jobs: dict[str, dict[str, Any]] = {}
        if not path.is_file():
            return jobs
        kept: list[str] = []
        for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                continue  # cut short by a kill
            if (
                not isinstance(entry, dict)
                or entry.get("fingerprint") != self.fingerprint
                or "job" not in entry
            ):
                continue
            jobs[str(entry["job"])] = entry
            kept.append(line)
        atomic_write_text(path, "".join(k + "\n" for k in kept))
        return jobs

    def record(self, job: str, data: dict[str, Any]) -> dict[str, Any]:
        """Append a finished job (flushed and synced); returns the entry."""
        if self._journal is None:
            self._journal = open(self.path / _JOURNAL, "a", encoding="utf-8")  # noqa: SIM115
        entry = {"job": job, "fingerprint": self.fingerprint, **data}
        self._journal.write(json.dumps(entry, sort_keys=True) + "\n")
        self._journal.flush()
        os.fsync(self._journal.fileno())
        return entry

    def close(self) -> None:
        """Close the journal."""
        if self._journal is not None:
            self._journal.close()
            self._journal = None

    @contextlib.contextmanager
    def locked(self) -> Iterator[DesignDir]:
        """Hold the directory's lock (one line if another process has it) and close the journal after."""
        self.path.mkdir(parents=True, exist_ok=True)
        with lock_directory(self.path, "design run directory"):
            try:
                yield self
            finally:
                self.close()
