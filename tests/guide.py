"""The command lines of ``docs/getting-started.md``, extracted from its fenced ``bash`` blocks and run in order.

A block fenced ```` ```bash setup ```` is the installation (what CI has already done, and the README's first
command); every other ``bash`` block's lines run, one command per line (``#`` comments dropped), in one working
folder, as a user would type them. ``ident`` and ``control`` lines run in-process through their ``main`` (the
same code as the entry points, without paying Python's start-up per line; globs expanded as a shell would), any
other line through ``bash``.
"""

from __future__ import annotations

import contextlib
import glob
import io
import os
import re
import shlex
import subprocess
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GUIDE = ROOT / "docs" / "getting-started.md"
FENCE = re.compile(r"^```(\w*)(?:[ \t]+(\w+))?[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)


@dataclass(frozen=True)
class Ran:
    command: str
    code: int
    out: str
    err: str


def blocks(text: str) -> list[tuple[str, str, str]]:
    """``(language, tag, body)`` of every fenced block, in order."""
    return [(m.group(1), m.group(2) or "", m.group(3)) for m in FENCE.finditer(text)]


def command_lines(body: str) -> list[str]:
    """One command per non-empty line, comments dropped, ``\\`` continuations joined."""
    out, pending = [], ""
    for raw in body.splitlines():
        line = pending + raw.split(" #")[0].strip() if not raw.lstrip().startswith("#") else pending
        if line.endswith("\\"):
            pending = line[:-1].rstrip() + " "
            continue
        pending = ""
        if line.strip():
            out.append(line.strip())
    return out


def guide_commands(text: str | None = None) -> tuple[list[str], list[str]]:
    """``(setup lines, lines to run)`` of the guide."""
    text = GUIDE.read_text(encoding="utf-8") if text is None else text
    setup, run = [], []
    for language, tag, body in blocks(text):
        if language == "bash":
            (setup if tag == "setup" else run).extend(command_lines(body))
    return setup, run


def _in_process(argv: list[str]) -> tuple[int, str, str]:
    from control.cli import main as control_main
    from ident.cli import main as ident_main

    main = {"ident": ident_main, "control": control_main}[argv[0]]
    expanded: list[str] = []
    for arg in argv[1:]:
        expanded += sorted(glob.glob(arg)) if any(c in arg for c in "*?[") else [arg]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(expanded)
    return code, out.getvalue(), err.getvalue()


def run_guide(folder: Path) -> list[Ran]:
    """Run every command line of the guide in ``folder``, in order; stops after the first that fails."""
    _, lines = guide_commands()
    ran: list[Ran] = []
    before = Path.cwd()
    os.chdir(folder)
    try:
        for line in lines:
            argv = shlex.split(line)
            if argv[0] in ("ident", "control") and not any(c in line for c in "|;&><$`"):
                code, out, err = _in_process(argv)
            else:
                done = subprocess.run(["bash", "-c", line], capture_output=True, text=True, timeout=300)
                code, out, err = done.returncode, done.stdout, done.stderr
            ran.append(Ran(line, code, out, err))
            if code != 0:
                break
    finally:
        os.chdir(before)
    return ran
