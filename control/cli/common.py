"""What the two CLIs (``ident`` and ``control``) share: signal handling from the first moment, subcommand
discovery, one-line error reporting, and the check of every output path before work starts.

Imports only the standard library at module level (and :mod:`control.interrupts`), so that ``control`` and
``ident`` install their signal handlers before numpy, pinocchio and casadi load. :func:`check_output_path` looks at
the file system (it creates and removes one empty probe file; nothing else).
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterable, NoReturn, Sequence

from control import interrupts
from control.exit_codes import EXIT_BAD_INPUT, EXIT_INTERRUPTED


def number(kind: str, *, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
           unit: str = "") -> Callable[[str], float]:
    """argparse ``type=`` for a finite number (``2``, ``0.5``, ``5e1``) in ``[lo, hi]`` (``(lo, hi]`` with
    ``lo_open``). NaN and ±inf are refused: a non-finite limit makes every comparison false. The error names the
    flag (``kind``) and the unit."""
    in_unit = f" ({unit})" if unit else ""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be a number{in_unit}, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{kind} must be a finite number{in_unit}, got {text!r}")
        if lo is not None and (value < lo or (lo_open and value == lo)):
            bound = "positive" if lo == 0 and lo_open else f"{'>' if lo_open else '≥'} {lo:g}"
            raise argparse.ArgumentTypeError(f"{kind} must be {bound}{in_unit}, got {text!r}")
        if hi is not None and value > hi:
            raise argparse.ArgumentTypeError(f"{kind} must be ≤ {hi:g}{in_unit}, got {text!r}")
        return value

    parse.__name__ = kind
    return parse


def positive_number(kind: str, unit: str = "") -> Callable[[str], float]:
    """argparse ``type=`` for a finite number > 0 (see :func:`number`)."""
    return number(kind, lo=0.0, lo_open=True, unit=unit)


def whole_number(kind: str, *, lo: int | None = None, unit: str = "") -> Callable[[str], int]:
    """argparse ``type=`` for a whole number ≥ ``lo``; ``5e1`` and ``50.0`` are 50, ``2.5`` is refused."""
    any_number = number(kind, unit=unit)
    in_unit = f" ({unit})" if unit else ""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            as_float = any_number(text)
            if not as_float.is_integer():
                raise argparse.ArgumentTypeError(f"{kind} must be a whole number{in_unit}, got {text!r}") from None
            value = int(as_float)
        if lo is not None and value < lo:
            raise argparse.ArgumentTypeError(f"{kind} must be ≥ {lo}{in_unit}, got {text!r}")
        return value

    parse.__name__ = kind
    return parse


ROBOT_HELP = "a real UR controller's address (or `control fake-ur`'s); without it, the simulator"


def robot_host(text: str) -> str:
    """argparse ``type=`` of ``--robot HOST``: an address, never empty (an empty one would mean the simulator)."""
    host = text.strip()
    if not host or any(c.isspace() for c in host):
        raise argparse.ArgumentTypeError(f"--robot needs the controller's address (a host name or IP), got {text!r}; "
                                         "leave --robot out to run the simulator")
    return host


def add_robot_or_scenario(group: Any, scenario_help: str) -> None:
    """``--robot HOST`` or ``--scenario FILE`` (the simulator's), never both: argparse refuses the pair in one line.
    For the commands that move the arm through a sweep (``ident sweep``, ``ident excite``, ``control characterize``);
    ``control run`` accepts both and ignores the scenario with a note."""
    either = group.add_mutually_exclusive_group()
    either.add_argument("--robot", type=robot_host, default=None, metavar="HOST", help=ROBOT_HELP)
    either.add_argument("--scenario", type=Path, default=None, metavar="FILE", help=scenario_help)


SETTLE_MAX_S = 60.0
"""The longest rest before zeroing the sensor that a sweep accepts (s)."""


def settle_seconds(text: str) -> float:
    """argparse ``type=`` of ``--settle`` (s, 0–:data:`SETTLE_MAX_S`)."""
    return number("--settle", lo=0.0, hi=SETTLE_MAX_S, unit="s")(text)


def _writable_folder(folder: Path) -> bool:
    """Whether a file can be created in ``folder``: tried, as the permission bits lie for root and for /sys."""
    try:
        fd, probe = tempfile.mkstemp(prefix=".ur-floating-write-check-", dir=folder)
    except OSError:
        return False
    os.close(fd)
    os.unlink(probe)
    return True


def check_output_path(path: str | Path, flag: str, *, folder: bool = False, suffixes: Iterable[str] = (),
                      refuse_existing: str | None = None, not_one_of: Iterable[str | Path] = ()) -> Path:
    """Check before any work starts that ``path`` (the value of ``flag``) can be written: raise
    :class:`control.errors.OutputPathError` with one line (what, where, how to fix) otherwise. Returns the path.

    ``folder``: the path names a directory to be created or filled (else a file). ``suffixes``: accepted file
    endings (``.csv``, ``.yaml``, …). ``refuse_existing``: when given, an existing file is refused (data that
    would be lost) and the string is the fix offered (e.g. "pass --overwrite").
    ``not_one_of``: inputs of the same command the output must not replace.

    Reads the file system; to prove a folder writable it creates and removes one empty hidden file in the
    nearest existing ancestor (nothing else is written, no folder is created).
    """
    from control.errors import OutputPathError

    target = Path(path)

    def refuse(problem: str, fix: str) -> OutputPathError:
        return OutputPathError(f"{flag} {target}: {problem}; {fix}")

    for other in not_one_of:
        if Path(other).exists() and target.exists() and os.path.samefile(other, target):
            raise refuse("is one of this command's inputs and would be replaced", "write to another file")
    if target.exists():
        if folder and not target.is_dir():
            raise refuse("is a file, not a folder", "name a folder (new or existing)")
        if not folder and target.is_dir():
            raise refuse("is a folder", "name a file inside it")
        if refuse_existing is not None and not folder:
            raise refuse("already exists and would be overwritten", refuse_existing)
    wanted = tuple(suffixes)
    if not folder and wanted and target.suffix.lower() not in wanted:
        raise refuse(f"must end in {' or '.join(wanted)}", f"name a {wanted[0]} file")
    ancestor = target if folder else target.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise refuse(f"{ancestor} is a file, so nothing can be created under it", "choose a path in a folder")
    if not _writable_folder(ancestor):
        raise refuse(f"cannot write in {ancestor.resolve()} (permission denied or a read-only file system)",
                     "choose a folder you can write to")
    if not folder and target.exists() and not os.access(target, os.W_OK):
        raise refuse("exists and is read-only", "make it writable or choose another file")
    return target


class UsageError(Exception):
    """A command line argparse refused; :func:`run_cli` prints it as one line and returns exit 2."""


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a refused command line is one line naming the command and where its help is, and it is
    returned as exit 2 by :func:`run_cli` rather than ``sys.exit`` (so in-process callers get the code back)."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: error: {message} (see '{self.prog} --help')")


def build_parser(prog: str, description: str, modules: Sequence[str]) -> argparse.ArgumentParser:
    """Parser whose subcommands come from ``modules``; each has ``add_parser(subparsers)`` setting ``func``."""
    parser = OneLineParser(prog=prog, description=description,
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


def _end_without_abandoned_calls(code: int) -> None:
    """After a command that used ur_rtde (:func:`control.robot.rtde_calls.exit_hard`), end the process now with
    ``code``, the logs already closed and the streams flushed: the interpreter's shutdown would wait for a call
    left running, or spend a second in ur_rtde's destructors with signals unanswered. Otherwise return."""
    calls = sys.modules.get("control.robot.rtde_calls")
    if calls is None or not calls.exit_hard():
        return
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


def run_cli(prog: str, description: str, modules: Sequence[str], argv: Sequence[str] | None = None) -> int:
    """Run one command line of ``prog``. Ctrl-C or SIGTERM at any moment, imports and parser included, ends it
    with one line and :data:`EXIT_INTERRUPTED`; a user error with one line and :data:`EXIT_BAD_INPUT`."""
    code = _run_cli(prog, description, modules, argv)
    if argv is None:
        _end_without_abandoned_calls(code)
    return code


def _run_cli(prog: str, description: str, modules: Sequence[str], argv: Sequence[str] | None = None) -> int:
    """:func:`run_cli` up to the exit code."""
    previous = interrupts.install()
    interrupts.reset()
    command = ""
    try:
        parser = build_parser(prog, description, modules)
        try:
            args = parser.parse_args(argv)
        except UsageError as exc:
            print(exc, file=sys.stderr)
            return EXIT_BAD_INPUT
        from control.errors import USER_ERRORS  # after parsing: it loads the numerical stack, which --help needs not
        command = f" {args.command}" if getattr(args, "command", None) else ""
        if not getattr(args, "func", None):
            parser.print_help()
            return EXIT_BAD_INPUT
        try:
            code = int(args.func(args) or 0)
            lost = interrupts.pending()
            if lost is not None and code == 0:
                raise lost  # a signal some library swallowed on the way: the user still asked to stop
            return code
        except USER_ERRORS as exc:
            print(f"{prog}{command}: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    except KeyboardInterrupt as exc:
        reason = exc.reason if isinstance(exc, interrupts.Interrupted) else "interrupted by Ctrl-C (SIGINT)"
        print(f"{prog}{command}: {reason}", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if argv is None:  # the process's own command line, about to exit: a late signal changes nothing now
            interrupts.hold()
        else:  # in-process (control demo's stages, tests): give the caller its handlers back
            interrupts.restore(previous)
            interrupts.reset()
