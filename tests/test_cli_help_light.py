"""``ident --help``, ``control --help`` and every subcommand's ``--help`` load none of the numerical stack.

The parsers are built from standard-library modules and the few constants they show (``configs``,
:mod:`ident.options`, :mod:`trajectories.paper_protocol`); each command imports what it needs when it runs. This
checks the modules a fresh interpreter holds after printing each help (their wall time is measured by
``benchmarks/cli_help.py``, not here).
"""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("numpy", "scipy", "casadi", "pinocchio", "mujoco", "matplotlib", "yaml", "viser", "rtde_control", "tqdm")

PROBE = f"""
import contextlib, io, json, sys
from control.cli import main as control_main
from ident.cli import main as ident_main
lines = {{}}
for main, argv in [(ident_main, ["--help"]), (control_main, ["--help"])] + [
        (ident_main, [c, "--help"]) for c in ("sweep", "fit", "excite")] + [
        (control_main, [c, "--help"]) for c in ("run", "validate", "demo", "view", "characterize", "fake-ur")]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        try:
            main(argv)
        except SystemExit:
            pass
    lines[main.__module__ + " " + " ".join(argv)] = out.getvalue().count("\\n")
print(json.dumps({{"help_lines": lines, "heavy": sorted(m for m in sys.modules if m.split(".")[0] in {HEAVY!r})}}))
"""


def test_every_help_prints_without_the_numerical_stack() -> None:
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True, timeout=60)
    found = json.loads(done.stdout.strip().splitlines()[-1])
    assert len(found["help_lines"]) == 11
    assert all(n > 5 for n in found["help_lines"].values()), found["help_lines"]  # each help really printed
    assert found["heavy"] == [], f"--help loaded {found['heavy']}: import them inside the command's run function"
