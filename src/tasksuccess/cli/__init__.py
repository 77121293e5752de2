"""`tasksuccess ...`: a thin command-line layer over the public API.

One module per command, its handler beside its parser; what several share (one-line option errors, number types,
reader and inference flags, reading the demos named) is in common.py.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings

from tasksuccess.cli import (adapt, demos, ensemble, evaluate, experiments, export, label, models, predict, relabel,
                             train)
from tasksuccess.cli.common import Parser
from tasksuccess.core.errors import TaskSuccessError, TaskSuccessWarning

# in the order --help lists them
COMMANDS = (demos, models, train, adapt, ensemble, evaluate, predict, label, relabel, experiments, export)


def build_parser() -> argparse.ArgumentParser:
    from tasksuccess import __version__

    parser = Parser(prog="tasksuccess", description="Task-success classifiers for robot manipulation.")
    parser.add_argument("--version", action="version", version=f"tasksuccess {__version__}")
    parser.add_argument("--debug", action="store_true", help="show a full traceback on errors")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    for command in COMMANDS:
        command.add_command(commands)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Our own warnings as one plain line; others as Python prints them."""
    if issubclass(category, TaskSuccessWarning):
        print(f"tasksuccess: warning: {message}", file=sys.stderr)
    else:
        _python_show_warning(message, category, filename, lineno, file, line)


_python_show_warning = warnings.showwarning


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    warnings.showwarning = _show_warning
    try:
        args.handler(args)
        sys.stdout.flush()
    except TaskSuccessError as error:
        if args.debug:
            raise
        print(f"tasksuccess: error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("tasksuccess: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `tasksuccess predict ... | head` closed the pipe: stop quietly, as cat does
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 141
    finally:
        warnings.showwarning = _python_show_warning
    return 0
