"""The committed files of a logs tree: what ``studies/report.py`` may read (docs/studies.md).

In a git work tree the committed results are the files git tracks (``git ls-files``):
a smoke run, a local demo or an unfinished run left on disk (all in ignored
folders) is never read, so the report is the same on every clone. Outside git (a
copied logs folder, as in the tests) every file is taken as committed.
"""

from __future__ import annotations

import json
import subprocess
from collections.abc import Iterable
from pathlib import Path
from typing import Any

__all__ = ["CommittedFiles", "holds_committed", "is_tracked", "read_json_object"]


def read_json_object(path: Path) -> dict[str, Any] | None:
    """A JSON file's top-level object, or ``None`` when it is missing, unreadable or not an object
    (a study's or run's ``config.json``, ``run_info.json``)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    return data if isinstance(data, dict) else None


def _tracked(root: Path) -> frozenset[Path] | None:
    """Resolved paths of the files git tracks under ``root``; ``None`` when ``root`` is not in git."""
    try:
        res = subprocess.run(
            ["git", "-C", str(root), "ls-files", "-z", "--", "."],
            capture_output=True,
            check=False,
        )
    except OSError:
        return None
    if res.returncode != 0:
        return None
    names = [n for n in res.stdout.decode("utf-8", "surrogateescape").split("\0") if n]
    return frozenset((root / n).resolve() for n in names)


class CommittedFiles:
    """The files under ``root`` that count as committed results.

    Args:
        root: The logs folder.
        tracked: The committed files (resolved paths); by default those git tracks under
            ``root``, or every file when ``root`` is not in a git work tree.
    """

    def __init__(self, root: Path, tracked: Iterable[Path] | None = None) -> None:
        self.root = Path(root)
        self.files = (
            frozenset(Path(p).resolve() for p in tracked) if tracked is not None else _tracked(self.root)
        )

    @property
    def in_git(self) -> bool:
        """Whether the committed set is git's (else every file counts)."""
        return self.files is not None

    def has(self, path: Path) -> bool:
        """Whether ``path`` is a committed file."""
        path = Path(path)
        return path.is_file() and (self.files is None or path.resolve() in self.files)

    def glob(self, base: Path, pattern: str) -> list[Path]:
        """The committed files under ``base`` matching ``pattern`` (``Path.glob``), sorted."""
        return sorted(p for p in Path(base).glob(pattern) if self.has(p))

    def rglob(self, base: Path, pattern: str) -> list[Path]:
        """The committed files anywhere under ``base`` matching ``pattern``, sorted."""
        return sorted(p for p in Path(base).rglob(pattern) if self.has(p))


def is_tracked(path: Path) -> bool:
    """Whether git tracks the file ``path`` (False outside a git work tree)."""
    path = Path(path)
    if not path.is_file():
        return False
    try:
        res = subprocess.run(
            ["git", "-C", str(path.parent), "ls-files", "--error-unmatch", "--", path.name],
            capture_output=True,
            check=False,
        )
    except OSError:
        return False
    return res.returncode == 0


def holds_committed(folder: Path) -> bool:
    """Whether git tracks any file under ``folder`` (False outside a git work tree or when absent)."""
    folder = Path(folder)
    if not folder.is_dir():
        return False
    try:
        res = subprocess.run(
            ["git", "-C", str(folder), "ls-files", "--", "."], capture_output=True, check=False
        )
    except OSError:
        return False
    return res.returncode == 0 and bool(res.stdout.strip())
