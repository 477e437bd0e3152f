"""The command-line contract of every study script, the CLI's own (docs/studies.md).

* :func:`study_arguments`: one parser builder; each option means one thing in every study
  (``--seeds N`` is a count, seeds ``0..N-1``; ``--seed-list S [S ...]`` names them) and is
  parsed by the CLI's bounded types (:mod:`mkalpha_mj.cli.options`, :mod:`mkalpha_mj.util.safe_io`);
* :func:`claim_folder`, :func:`check_owner`: an output folder is owned by one study (its
  :data:`OWNER_FILE` names it; a ``config.json`` of another study counts too): another study's
  folder is refused before any work;
* :func:`run_study`: a bad value, a refused folder, an unwritable output is one line on
  stderr and exit status 2; Ctrl-C (or SIGTERM) one line and 130 (143), no traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from mkalpha_mj.cli.options import EXIT_BAD_INPUT, EXIT_TERMINATED, WORKERS, Parser
from mkalpha_mj.util.safe_io import SEED_MAX, bounded_int, check_writable_output, one_line

__all__ = [
    "BACKENDS",
    "EPISODES",
    "OWNER_FILE",
    "SEED",
    "SEED_COUNT",
    "add_backend",
    "add_out",
    "add_seeds",
    "check_owner",
    "claim_folder",
    "output_dir",
    "run_study",
    "seeds_of",
    "study_arguments",
]

OWNER_FILE = ".study"
"""The marker file of a study's output folder: the study's name and a newline."""

BACKENDS = ("serial", "process", "ray", "batch")
SEED = bounded_int(0, SEED_MAX)
SEED_COUNT = bounded_int(1, 1000)
EPISODES = bounded_int(1, 10_000)


def output_dir(value: str) -> Path:
    """An output folder that can be written (tested by creating a file in it or its nearest parent)."""
    try:
        return check_writable_output(value, directory=True)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def study_arguments(prog: str, doc: str | None) -> argparse.ArgumentParser:
    """A study's parser: one-line errors with exit status 2, every default shown in ``--help``."""
    from studies.common.options import HelpFormatter

    description = (doc or "").strip().splitlines()[0] if doc else None
    return Parser(prog=prog, description=description, formatter_class=HelpFormatter)


def add_out(ap: argparse.ArgumentParser, default: Path, committed_budget: str) -> None:
    """``--out``: the output folder (default ``default`` at the committed budget)."""
    ap.add_argument(
        "--out",
        type=output_dir,
        default=None,
        help=f"output folder (default {default} at budget {committed_budget}, else "
        f"{default}/budget_<budget>, which git ignores)",
    )


def add_backend(ap: argparse.ArgumentParser, workers_default: int | None = None) -> None:
    """``--backend`` and ``--workers``, bounded as the CLI's."""
    ap.add_argument("--backend", default="process", choices=BACKENDS, help="where episodes run")
    ap.add_argument(
        "--workers",
        type=WORKERS,
        default=workers_default,
        help="worker processes" + (" (default: all cores)" if workers_default is None else ""),
    )


def add_seeds(ap: argparse.ArgumentParser, default: int, what: str = "runs") -> None:
    """``--seeds N`` (a count: seeds 0..N-1) and ``--seed-list S [S ...]`` (those seeds instead)."""
    ap.add_argument("--seeds", type=SEED_COUNT, default=default, help=f"how many seeds of {what} (0..N-1)")
    ap.add_argument(
        "--seed-list", type=SEED, nargs="+", default=None, help="these root seeds instead of 0..N-1"
    )


def seeds_of(args: argparse.Namespace) -> list[int]:
    """The seeds asked for: ``--seed-list`` when given (duplicates refused), else ``0..--seeds - 1``.

    Raises:
        ValueError: When ``--seed-list`` names a seed twice.
    """
    if args.seed_list is None:
        return list(range(args.seeds))
    if len(set(args.seed_list)) != len(args.seed_list):
        raise ValueError(f"--seed-list names a seed twice: {' '.join(map(str, args.seed_list))}")
    return list(args.seed_list)


def _owner(folder: Path) -> str | None:
    """The study that owns ``folder``: its marker file's, else its ``config.json``'s ``study``."""
    marker = folder / OWNER_FILE
    if marker.is_file():
        return marker.read_text(encoding="utf-8", errors="replace").strip() or None
    cfg = folder / "config.json"
    if cfg.is_file():
        try:
            data = json.loads(cfg.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        if isinstance(data, dict) and isinstance(data.get("study"), str):
            return str(data["study"])
    return None


def check_owner(folder: Path, study: str) -> None:
    """Refuse ``folder`` when another study owns it (its marker, or its ``config.json``).

    Raises:
        ValueError: One line naming the folder and its owner.
    """
    owner = _owner(Path(folder))
    if owner is not None and owner != study:
        raise ValueError(f"{folder} holds the results of study {owner!r}, not {study!r}: pass another --out")


def claim_folder(folder: Path, study: str) -> Path:
    """Create ``folder`` (after :func:`check_owner`) and write its marker naming ``study``."""
    folder = Path(folder)
    check_owner(folder, study)
    folder.mkdir(parents=True, exist_ok=True)
    marker = folder / OWNER_FILE
    if not marker.is_file():
        marker.write_text(study + "\n", encoding="utf-8")
    return folder


def run_study(
    name: str, main: Callable[[Sequence[str] | None], int], argv: Sequence[str] | None = None
) -> int:
    """Run a study's ``main`` under the CLI's contract and return its exit status.

    A ``ValueError`` or ``OSError`` (a bad value, a refused folder, an unwritable output) is one
    line ``<name>: error: ...`` and status 2; Ctrl-C is ``<name>: interrupted`` and 130, SIGTERM
    ``<name>: terminated`` and 143 (:func:`mkalpha_mj.util.lifecycle.sigterm_as_interrupt`).
    """
    from mkalpha_mj.util.lifecycle import Terminated, sigterm_as_interrupt

    try:
        with sigterm_as_interrupt():
            return int(main(argv) or 0)
    except SystemExit as exc:  # argparse: --help (0) or a bad option (2, its line already printed)
        if isinstance(exc.code, int):
            return exc.code
        if exc.code is not None:  # a script's own message: printed once, in the one form
            text = str(exc.code).strip().removeprefix(f"{name}:").strip().removeprefix("error:").strip()
            print(f"{name}: error: {one_line(text)}", file=sys.stderr)
        return EXIT_BAD_INPUT if exc.code is not None else 0
    except (ValueError, OSError) as exc:
        text = str(exc).strip()
        message = one_line(text.splitlines()[0]) if text else type(exc).__name__
        print(f"{name}: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Terminated:
        print(f"{name}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return 130
