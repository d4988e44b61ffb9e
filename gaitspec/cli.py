"""What the three command-line tools (``optimise``, ``validate``, ``design``) share: their exit
statuses, a parser whose errors are one line and exit 2, the ``--torque-limit`` option, the
progress logger shown on the console, and a ``main`` that ends quietly when its output is piped
into a reader that stops early. Standard library only, as the rest of ``gaitspec``.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys

from . import parse_torque_limit, torque_limits

EXIT_OK, EXIT_FAIL, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error message and exit status 2 on bad usage."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


class BadUsage(Exception):
    """Bad input found after parsing: one line, exit 2; ``prog`` names the (sub)command in the
    message where it is not the tool's own name."""

    def __init__(self, message: str, *, prog: str | None = None):
        super().__init__(message)
        self.prog = prog


def whole_number(name: str, low: int, high: int):
    """An argparse type: a whole number in [low, high], else a one-line error naming ``name``."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a whole number, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{name} must be between {low} and {high}, got {value}")
        return value
    return parse


def add_torque_limit(parser: argparse.ArgumentParser, what: str) -> None:
    """``--torque-limit JOINT=NM`` (repeatable) on ``parser``; ``what`` says what it does."""
    parser.add_argument("--torque-limit", type=parse_torque_limit, action="append", default=[],
                        metavar="JOINT=NM",
                        help=f"{what} a robot whose JOINT (hip, knee or ankle, both legs) "
                        "actuators clamp at NM N*m instead of the model file's Table IV limits "
                        "(repeatable), e.g. knee=12.5")


def torque_limit_args(args) -> dict[str, float]:
    """``--torque-limit``'s limits, {joint: N*m}; a joint given twice is ``BadUsage``."""
    try:
        return torque_limits(args.torque_limit)
    except ValueError as exc:
        raise BadUsage(str(exc)) from None


def show_progress(logger: str, *, stderr: bool = False) -> None:
    """The library's progress lines (``logging.getLogger(logger)``) on stdout (``stderr``: there,
    for a tool whose stdout carries its results)."""

    class Console(logging.Handler):
        def emit(self, record):  # the console of the moment (tests swap sys.stdout)
            print(self.format(record), file=sys.stderr if stderr else sys.stdout, flush=True)

    log = logging.getLogger(logger)
    if not any(type(h).__name__ == "Console" for h in log.handlers):
        log.addHandler(Console())
        log.setLevel(logging.INFO)
        log.propagate = False


def run_main(prog: str, dispatch, argv: list[str] | None) -> int:
    """``dispatch(argv)``'s exit status, with the tools' common endings: a pipe closed early is
    a quiet exit 0, ``BadUsage`` one line and 2, Ctrl-C 130, and a parser's exit (``--help``, a
    usage error) its status, returned rather than raised."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        status = dispatch(argv)
        sys.stdout.flush()  # a pipe closed early fails here, inside the handler below
        return status
    except BrokenPipeError:  # output piped into e.g. head: stop quietly
        # What is still buffered goes nowhere, so that the exit's flush cannot fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except BadUsage as exc:
        print(f"{exc.prog or prog}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else (EXIT_OK if exc.code is None else EXIT_BAD_INPUT)
    except KeyboardInterrupt:
        print(f"\n{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


__all__ = ["BadUsage", "EXIT_BAD_INPUT", "EXIT_FAIL", "EXIT_INTERRUPTED", "EXIT_OK", "Parser",
           "add_torque_limit", "run_main", "show_progress", "torque_limit_args", "whole_number"]
