"""What the two CLIs (``ident`` and ``control``) share: subcommand discovery and one-line error reporting."""

from __future__ import annotations

import argparse
import importlib
import math
import sys
from typing import Callable
from typing import Sequence

from control.errors import USER_ERRORS

EXIT_BAD_INPUT = 2
EXIT_FAULT = 3
EXIT_INTERRUPTED = 130


def positive_number(kind: str) -> Callable[[str], float]:
    """argparse ``type=`` for a finite number > 0; the error names the flag (``kind``)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be a number, got {text!r}") from None
        if not (math.isfinite(value) and value > 0.0):
            raise argparse.ArgumentTypeError(f"{kind} must be a positive number, got {text!r}")
        return value

    parse.__name__ = kind
    return parse


def build_parser(prog: str, description: str, modules: Sequence[str]) -> argparse.ArgumentParser:
    """Parser whose subcommands come from ``modules``; each has ``add_parser(subparsers)`` setting ``func``."""
    parser = argparse.ArgumentParser(prog=prog, description=description,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in modules:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # a subcommand not built yet; the others still work
                continue
            raise
        module.add_parser(sub)
    return parser


def run_cli(prog: str, description: str, modules: Sequence[str], argv: Sequence[str] | None = None) -> int:
    parser = build_parser(prog, description, modules)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return int(args.func(args) or 0)
    except USER_ERRORS as exc:
        print(f"{prog} {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"{prog} {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
