"""The ``mkalpha`` command line (README.md, "Command line"): argument parsing only.

Every command that draws at random takes ``--seed`` (``view``, ``gp table`` and
``export-c`` draw nothing and have none), writes only where ``--out``/``-o`` says
(default under ``logs/``), shows progress on long work (on stderr), and exits
non-zero with a one-line error and no traceback on bad input. Each command is
a small ``add_<name>`` function that registers its sub-parser and a handler
that calls the library, in the module of its group:

* :mod:`~mkalpha_mj.cli.tools`: ``gp table``, ``export-c``, ``mjcf``, ``bench``;
* :mod:`~mkalpha_mj.cli.runs`: ``ga`` and ``online``;
* :mod:`~mkalpha_mj.cli.evolve`: ``evolve gp|nn|climb|codesign``;
* :mod:`~mkalpha_mj.cli.design`: ``design``;
* :mod:`~mkalpha_mj.cli.episodes`: ``evaluate``, ``record``, ``view``;
* :mod:`~mkalpha_mj.cli.options`: what they share (option groups, the run's subscribers).
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
from collections.abc import Sequence

from mkalpha_mj.cli import design, episodes, evolve, runs, tools
from mkalpha_mj.cli.options import (
    EXIT_BAD_INPUT,
    EXIT_TERMINATED,
    EXIT_WORKERS_DIED,
    CliError,
    Parser,
    close_printers,
)
from mkalpha_mj.util.safe_io import one_line

__all__ = ["COMMANDS", "build_parser", "main"]

COMMANDS = (
    tools.add_mjcf,
    runs.add_ga,
    evolve.add_evolve,
    design.add_design,
    episodes.add_evaluate,
    episodes.add_record,
    episodes.add_view,
    tools.add_export_c,
    runs.add_online,
    tools.add_bench,
    tools.add_gp,
)
"""The commands, in the order ``mkalpha --help`` lists them: the pipeline's (scene, layout,
controller, its evaluation, recording and view, C export), then the on-line baseline, the
benchmark and the GP expression tool."""


def build_parser() -> argparse.ArgumentParser:
    """The full ``mkalpha`` parser."""
    parser = Parser(
        prog="mkalpha",
        description="MKalpha in MuJoCo: evolve sensor layouts and obstacle-avoidance controllers "
        "(Chandrasekaran, Nadig, Rasheed), evaluate and record them, export them as C.",
        epilog="Run 'mkalpha COMMAND --help' for a command's options; README.md ('Command line') "
        "has the table of commands.",
    )
    parser.add_argument("--quiet", "-q", action="store_true", help="no progress output")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for add in COMMANDS:
        add(sub)
    _quiet_after_the_command(parser)
    return parser


def _quiet_after_the_command(parser: argparse.ArgumentParser) -> None:
    """``--quiet``/``-q`` after the command too: every leaf sub-parser takes it (its default is
    left unset, so ``mkalpha -q CMD`` keeps the top level's value)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs and parser.prog != "mkalpha":
        parser.add_argument(
            "--quiet", "-q", action="store_true", default=argparse.SUPPRESS, help="no progress output"
        )
    for action in subs:
        for child in dict.fromkeys(action.choices.values()):
            _quiet_after_the_command(child)


@functools.lru_cache(maxsize=1)
def _parser() -> argparse.ArgumentParser:
    """The parser, built once per process (parsing does not change it; building costs ms)."""
    return build_parser()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mkalpha`` console script."""
    from mkalpha_mj.util.lifecycle import Terminated, WorkersDiedError, sigterm_as_interrupt

    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # a bad option (one line, exit 2) or --help (exit 0)
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    try:
        with sigterm_as_interrupt():  # SIGTERM cleans up like Ctrl-C: pools, viewers, temp files
            return int(args.handler(args) or 0)
    except (CliError, ValueError, OSError, RecursionError) as exc:
        text = str(exc).strip()
        if isinstance(exc, RecursionError):
            text = "the input is nested too deeply"
        close_printers()
        message = one_line(text.splitlines()[0]) if text else type(exc).__name__
        print(f"mkalpha {args.command}: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except WorkersDiedError as exc:  # not the input's fault: exit 1, one line
        close_printers()
        message = one_line(str(exc).strip() or "the evaluation workers died")
        print(f"mkalpha {args.command}: error: {message}", file=sys.stderr)
        if exc.exit_at_once:  # a dead local raylet: the interpreter's teardown would crash
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(EXIT_WORKERS_DIED)
        return EXIT_WORKERS_DIED
    except Terminated:
        print(f"mkalpha {args.command}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        close_printers()
        print(f"mkalpha {args.command}: interrupted", file=sys.stderr)
        return 130
    finally:
        close_printers()
