"""Shared pytest fixtures. Tests run against the simulator only; nothing here touches a real robot."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(scope="session")
def getting_started(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list]:
    """``docs/getting-started.md`` run once, command by command, in a fresh folder: ``(folder, [Ran, ...])``.

    Shared by the guide's own test, ``control demo``'s end-to-end test (the guide's first command is the demo) and
    the check that the demo's report carries no development bookkeeping, so the demo runs once per session."""
    from guide import run_guide

    folder = tmp_path_factory.mktemp("getting-started")
    return folder, run_guide(folder)
