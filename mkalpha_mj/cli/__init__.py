"""The ``mkalpha`` command line (README.md, "Command line"): argument parsing only.

Every command takes ``--seed``, writes only where ``--out``/``-o`` says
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
import sys
from collections.abc import Sequence

from mkalpha_mj.cli import design, episodes, evolve, runs, tools
from mkalpha_mj.cli.options import EXIT_BAD_INPUT, EXIT_TERMINATED, CliError, Parser, close_printers
from mkalpha_mj.safe_io import one_line

__all__ = ["COMMANDS", "build_parser", "main"]

COMMANDS = (
    tools.add_gp,
    tools.add_export_c,
    runs.add_ga,
    tools.add_mjcf,
    episodes.add_evaluate,
    tools.add_bench,
    evolve.add_evolve,
    design.add_design,
    runs.add_online,
    episodes.add_record,
    episodes.add_view,
)
"""The commands, in the order ``mkalpha --help`` lists them."""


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
    return parser


@functools.lru_cache(maxsize=1)
def _parser() -> argparse.ArgumentParser:
    """The parser, built once per process (parsing does not change it; building costs ms)."""
    return build_parser()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mkalpha`` console script."""
    from mkalpha_mj.lifecycle import Terminated, sigterm_as_interrupt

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
    except Terminated:
        print(f"mkalpha {args.command}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        close_printers()
        print(f"mkalpha {args.command}: interrupted", file=sys.stderr)
        return 130
    finally:
        close_printers()
