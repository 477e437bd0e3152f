"""What the commands share: the one-line parser, option groups, and the run's subscribers.

Option groups (each added by one function, the same text in every command that has it):
``--seed``/``--out`` (:func:`common`), ``--layout``, ``--arena``/``--arena-seed``,
``--backend``/``--workers``/``--address``, ``--fidelity``, and the options of every run
command (``ga``, ``evolve``, ``online``): ``--record``, ``--config``/``--set``,
``--connect``/``--spawn`` (:func:`add_run_options`). The run's subscribers made from them
(:mod:`mkalpha_mj.evolve.loop.observers`): :func:`recorders` and :func:`progress_printer`.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, TypeVar

from mkalpha_mj.util.safe_io import MAZE_SEED_MAX, SEED_MAX, bounded_int, check_writable_output, one_line
from mkalpha_mj.world.layout import PAPER_GENOME

if TYPE_CHECKING:
    from mkalpha_mj.recording import RunRecording
    from mkalpha_mj.util.progress import ProgressPrinter

__all__ = [
    "ARENA_SEED",
    "EXIT_BAD_INPUT",
    "EXIT_TERMINATED",
    "EXIT_WORKERS_DIED",
    "WORKERS",
    "CliError",
    "Parser",
    "add_arena",
    "add_backend",
    "add_fidelity",
    "add_layout",
    "add_live_options",
    "add_run_options",
    "check_resume_overrides",
    "close_printers",
    "common",
    "given",
    "layout_sets",
    "output_dir",
    "output_file",
    "overridden",
    "progress_printer",
    "recorders",
    "refuse_seed",
    "track_given",
    "viewer_url",
]

T = TypeVar("T")
EXIT_BAD_INPUT = 2
EXIT_TERMINATED = 143
EXIT_WORKERS_DIED = 1
"""The evaluation workers died for good (``lifecycle.WorkersDiedError``): one line, no traceback."""
WORKERS = bounded_int(1, 256)
ARENA_SEED = bounded_int(0, MAZE_SEED_MAX)


class CliError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (no usage block)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {one_line(message)}\n")


# ------------------------------------------------------------- options given
class _NoteGiven(argparse.Action):
    """An action that also notes its option in ``namespace.given_options`` (mixed in first)."""

    def __call__(self, parser: Any, namespace: Any, values: Any, option_string: Any = None) -> None:
        super().__call__(parser, namespace, values, option_string)
        namespace.given_options = {*given(namespace), self.dest}


class _GivenStore(_NoteGiven, argparse._StoreAction):
    pass


class _GivenStoreTrue(_NoteGiven, argparse._StoreTrueAction):
    pass


class _GivenAppend(_NoteGiven, argparse._AppendAction):
    pass


def track_given(p: argparse.ArgumentParser) -> None:
    """Options added to ``p`` after this note, when given, their dest in ``args.given_options``."""
    p.register("action", None, _GivenStore)
    p.register("action", "store", _GivenStore)
    p.register("action", "store_true", _GivenStoreTrue)
    p.register("action", "append", _GivenAppend)


def given(args: argparse.Namespace) -> set[str]:
    """The dests of the options given on the command line (of a parser under :func:`track_given`)."""
    return set(getattr(args, "given_options", ()))


# ------------------------------------------------------------- option groups
def _arena(text: str) -> str:
    from mkalpha_mj.world.arenas import ARENA_NAMES

    if text not in ARENA_NAMES:
        choose = ", ".join(ARENA_NAMES)
        raise argparse.ArgumentTypeError(f"unknown arena {text[:40]!r}; choose one of {choose}")
    return text


def common(p: argparse.ArgumentParser, *, out: str | None = None, seed_max: int = SEED_MAX) -> None:
    """``--seed`` (0..``seed_max``) and, with a default ``out``, ``--out``/``-o``."""
    p.add_argument(
        "--seed",
        type=bounded_int(0, seed_max),
        default=0,
        help=f"root random seed, 0..{seed_max} (default 0)",
    )
    if out is not None:
        p.add_argument("--out", "-o", default=out, help=f"output path (default {out})")


class _NoSeed(argparse.Action):
    """``--seed`` on a command that draws nothing at random: a one-line error, not a silent no-op."""

    def __call__(self, parser: Any, namespace: Any, values: Any, option_string: Any = None) -> None:
        shown = one_line(str(values))[:40]
        parser.error(f"--seed {shown}: this command draws nothing at random and takes no --seed")


def refuse_seed(p: argparse.ArgumentParser) -> None:
    """A hidden ``--seed`` that says the command (``view``, ``gp table``, ``export-c``) has none."""
    p.add_argument("--seed", action=_NoSeed, help=argparse.SUPPRESS)


def add_layout(
    p: argparse.ArgumentParser,
    *,
    default: str | None = PAPER_GENOME,
    help: str = "genome string, 'uniform' or 'angles:A,B,..' (default the paper's)",
) -> None:
    """``--layout``: the sensor layout as text (:func:`mkalpha_mj.world.layout.parse_layout`)."""
    p.add_argument("--layout", default=default, help=help)


def add_arena(p: argparse.ArgumentParser, *, default: str = "maze", arena_seed: bool = True) -> None:
    """``--arena`` and (unless the command's ``--seed`` picks the maze) ``--arena-seed``."""
    p.add_argument("--arena", type=_arena, default=default, help=f"maze, box or complex (default {default})")
    if arena_seed:
        p.add_argument("--arena-seed", type=ARENA_SEED, default=0, help="arena seed (the maze; default 0)")


def add_backend(p: argparse.ArgumentParser) -> None:
    """``--backend``, ``--workers``, ``--address``: where episodes run (results do not depend on it)."""
    p.add_argument("--backend", default="process", help="serial, process, ray or batch (default process)")
    p.add_argument("--workers", type=WORKERS, default=None, help="worker processes (default: all cores)")
    p.add_argument("--address", default=None, help="Ray cluster address (ray backend)")


def add_fidelity(p: argparse.ArgumentParser) -> None:
    """``--fidelity``: the physics model."""
    p.add_argument(
        "--fidelity",
        choices=["wheeled", "planar"],
        default="wheeled",
        help="physics model: wheeled (the reference) or planar (about 3x faster; default wheeled)",
    )


def add_live_options(p: argparse.ArgumentParser) -> None:
    """``--connect [URL]`` and ``--spawn``: stream the recording to a rerun viewer too."""
    p.add_argument(
        "--connect",
        nargs="?",
        const="rerun+http://127.0.0.1:9876/proxy",
        default=None,
        metavar="URL",
        help="also stream the recording to a running rerun viewer while the file is written "
        "(default URL rerun+http://127.0.0.1:9876/proxy, the port `rerun` listens on; a port alone works)",
    )
    p.add_argument(
        "--spawn",
        action="store_true",
        help="start a rerun viewer (bound to 127.0.0.1) and stream the recording to it too",
    )


def add_run_options(p: argparse.ArgumentParser, *, record_help: str) -> None:
    """The options of every run command (``ga``, ``evolve``, ``online``): ``--record
    FILE.rrd`` (what it records: ``record_help``), ``--config FILE`` and ``--set
    KEY=VALUE`` (the run's config tree from a file, and dotted overrides,
    :mod:`mkalpha_mj.util.overrides`; applied after the command's own options), and
    ``--connect``/``--spawn``."""
    p.add_argument("--record", default=None, metavar="FILE.rrd", help=record_help)
    p.add_argument(
        "--config",
        default=None,
        metavar="FILE",
        help="the run's settings from a TOML or JSON file: a (partial) tree of its config, or a "
        "run's own config.json (whose seed it also takes unless --seed is given); unknown keys "
        "are an error",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one setting by its dotted key in that tree, e.g. task.collision_penalty=20 "
        "or evaluations=2000 (repeatable). Order: the command's options and --budget preset, "
        "then --config, then each --set",
    )
    add_live_options(p)


# ------------------------------------------------------------- what options make
def overridden(args: argparse.Namespace, config: T, seed: int, *first: str) -> tuple[T, int]:
    """``config`` with ``--config`` then ``--set`` applied, and the run's seed: a run's
    ``config.json`` gives its own seed unless ``--seed`` was given.

    ``first`` (``KEY=VALUE`` texts of the command's own options that depend on the robot: a
    given ``--layout``, ``evolve codesign --sensors``) are applied together with the
    ``--set``'s, before them: a genome for another robot (``--set robot.diameter_m=0.12``) has
    that robot's slot count, so the two must change at once (docs/robots.md)."""
    from mkalpha_mj.util.overrides import apply_options

    sets = [*first, *args.overrides]
    return apply_options(config, seed, args.config, sets, seed_given="seed" in given(args))


def layout_sets(args: argparse.Namespace) -> tuple[str, ...]:
    """``layout=...`` when ``--layout`` was given on the command line (it then goes with the
    ``--set``'s, :func:`overridden`), else nothing."""
    return (f"layout={args.layout}",) if "layout" in given(args) else ()


def check_resume_overrides(
    args: argparse.Namespace, out: Path, load: Callable[[Path], tuple[Any, int]]
) -> None:
    """Refuse ``--config``/``--set`` on ``--resume`` that change the saved config or seed (one
    line); ones that restate it are accepted (the saved config is what runs)."""
    from mkalpha_mj.util.overrides import check_restated
    from mkalpha_mj.util.safe_io import short_path

    if args.config is None and not args.overrides:
        return
    saved, saved_seed = load(out)
    check_restated(
        saved,
        saved_seed,
        args.config,
        args.overrides,
        seed_given="seed" in given(args),
        where=f"--resume {short_path(out)}",
    )


def viewer_url(args: argparse.Namespace, record: str | None) -> str | None:
    """The viewer url of --connect/--spawn (None without them); they need a recording file."""
    if args.connect is None and not args.spawn:
        return None
    if record is None:
        raise CliError("--connect and --spawn stream a recording: give --record FILE.rrd too")
    from mkalpha_mj import recording

    return recording.live_url(args.connect, args.spawn)


def recorders(args: argparse.Namespace, name: str) -> list[RunRecording]:
    """The run's ``--record`` subscriber (none without it), its path checked, titled ``name``,
    streaming to the viewer of ``--connect``/``--spawn`` too."""
    live = viewer_url(args, args.record)
    if args.record is None:
        return []
    from mkalpha_mj import recording

    return [recording.RunRecording(args.record, name=name, live=live)]


_PRINTERS: list[ProgressPrinter] = []


def progress_printer(enabled: bool) -> ProgressPrinter:
    """A progress printer on stderr (:class:`mkalpha_mj.util.progress.ProgressPrinter`: a tqdm
    bar with rate and time left on a terminal, a line every few seconds when piped), closed
    by :func:`close_printers`."""
    from mkalpha_mj.util.progress import ProgressPrinter

    printer = ProgressPrinter(enabled)
    _PRINTERS.append(printer)
    return printer


def close_printers() -> None:
    """End every progress printer's bar (before the result is printed, and on exit)."""
    while _PRINTERS:
        _PRINTERS.pop().close()


def output_dir(value: str, files: Sequence[str] = ()) -> Path:
    """An output directory, tested by creating a file in it (or its nearest existing parent),
    and each of the ``files`` the command writes there at its final path
    (:func:`mkalpha_mj.util.safe_io.check_replaceable`)."""
    return check_writable_output(value, directory=True, files=files)


def output_file(value: str, suffix: str | None = None) -> Path:
    """An output file, tested by creating a file beside it."""
    return check_writable_output(value, suffix=suffix)
