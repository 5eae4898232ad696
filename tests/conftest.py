"""Shared pytest fixtures. Tests run against the simulator only; nothing here touches a real robot."""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")
