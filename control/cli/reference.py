"""The command reference of the manual (``docs/reference/commands.md``), generated from the two CLIs' own parsers, so
the page cannot drift from ``--help``.

    python -m control.cli.reference > docs/reference/commands.md

:func:`commands_markdown` is pure (it builds the parsers and reads them; absolute paths of the installation are
written relative to the project, e.g. ``configs/mockup.yaml``); :func:`main` prints it. ``tests/test_docs.py``
checks that the shipped page is what this prints.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from configs import CONFIG_DIR
from control.cli import SUBCOMMANDS as CONTROL_SUBCOMMANDS
from control.cli import __doc__ as CONTROL_DOC
from control.cli.common import build_parser
from ident.cli import SUBCOMMANDS as IDENT_SUBCOMMANDS
from ident.cli import __doc__ as IDENT_DOC

PROJECT_ROOT = str(Path(CONFIG_DIR).parent) + "/"
USAGE_WIDTH = 118

HEADER = """\
# Command reference

Generated from the parsers (`python -m control.cli.reference > docs/reference/commands.md`); `--help` on any
command prints the same. Units are in each option's text; every command runs on the simulator unless `--robot
HOST` names a real controller. Exit codes: 0 done, 2 bad input (one line on stderr, nothing written), 3 a fault
during motion (controlled stop, log kept), 130 interrupted. Config keys: [config.md](config.md).
"""


def _relative(text: str) -> str:
    return text.replace(PROJECT_ROOT, "")


def _cell(text: str) -> str:
    return _relative(" ".join(text.split())).replace("|", "\\|")


def _option_rows(parser: argparse.ArgumentParser) -> list[str]:
    rows = ["| option | value | default | meaning |", "| --- | --- | --- | --- |"]
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)) or action.help == argparse.SUPPRESS:
            continue
        names = ", ".join(f"`{s}`" for s in action.option_strings) or f"`{action.dest}`"
        if action.nargs == 0:
            value = ""
        elif action.choices is not None:
            value = " \\| ".join(f"`{c}`" for c in action.choices)
        else:
            value = f"`{action.metavar or action.dest.upper()}`" + (" …" if action.nargs in ("+", "*") else "")
        default = action.default
        shown = "" if default in (None, False, argparse.SUPPRESS) or action.nargs == 0 else f"`{_cell(str(default))}`"
        meaning = (action.help or "") % {"default": default, "prog": parser.prog} if action.help else ""
        rows.append(f"| {names} | {value} | {shown} | {_cell(meaning)} |")
    return rows


def _command_section(name: str, parser: argparse.ArgumentParser) -> list[str]:
    out = [f"## `{name}`", ""]
    if parser.description:
        out += [_relative(parser.description.strip()), ""]
    usage = argparse.HelpFormatter(parser.prog, width=USAGE_WIDTH)  # a fixed width: the page is the same anywhere
    usage.add_usage(parser.usage, parser._actions, parser._mutually_exclusive_groups)
    out += ["```text", _relative(usage.format_help().strip()), "```", ""]
    out += _option_rows(parser) + [""]
    if parser.epilog:
        out += ["```text", _relative(parser.epilog.strip()), "```", ""]
    return out


def commands_markdown() -> str:
    """The whole page: both programs, each subcommand with its usage, options table and notes."""
    out = [HEADER]
    for prog, doc, modules in (("ident", IDENT_DOC, IDENT_SUBCOMMANDS), ("control", CONTROL_DOC, CONTROL_SUBCOMMANDS)):
        parser = build_parser(prog, doc.replace("``", "").strip(), modules)
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        out += [f"# `{prog}`", "", " ".join(doc.replace("``", "`").split()), ""]
        out += [f"- [`{prog} {name}`](#{prog}-{name})" for name in sub.choices] + [""]
        for name, child in sub.choices.items():
            out += _command_section(f"{prog} {name}", child)
    return "\n".join(out).rstrip() + "\n"


def main() -> int:
    sys.stdout.write(commands_markdown())
    return 0


if __name__ == "__main__":
    sys.exit(main())
