"""``--view`` flags: without the extra installed, one line and exit 2 before anything is written or moves; a
non-loopback address refused without its flag."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BLOCK_VISER = "import sys; sys.modules['viser'] = None; from {mod} import main; sys.exit(main({argv!r}))"
"""viser made unimportable (``import viser`` raises ImportError) before the CLI starts."""


def _run(mod: str, argv: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", BLOCK_VISER.format(mod=mod, argv=argv)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("mod, argv", [
    ("control.cli", ["run", "--view", "--duration", "1", "--log", "run.csv"]),
    ("control.cli", ["view", "run.csv"]),
    ("ident.cli", ["sweep", "--axis", "x", "--view", "--out", "sweep.csv"]),
    ("ident.cli", ["excite", "--dry-run", "--view", "--duration", "4"]),
])
def test_view_without_the_extra_is_one_line_and_exit_2(tmp_path: Path, mod: str, argv: list[str]) -> None:
    r = _run(mod, argv, tmp_path)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert "pip install -e '.[view]'" in lines[0] and "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_non_loopback_view_address_is_refused(tmp_path: Path) -> None:
    r = subprocess.run([sys.executable, "-m", "control.cli", "run", "--view", "--view-host", "192.168.1.10",
                        "--duration", "1", "--log", "run.csv"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 2
    assert "--view-allow-remote" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []
