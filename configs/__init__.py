"""Shipped YAML files: the mock-up (Table 1 defaults), robot limits and simulator scenarios.

This package holds data only; the one loader for these files is :mod:`control.config`.
"""

from pathlib import Path

CONFIG_DIR: Path = Path(__file__).resolve().parent
SCENARIO_DIR: Path = CONFIG_DIR / "scenarios"


def shipped(name: str) -> Path:
    """Path of a shipped config file, e.g. ``shipped("mockup.yaml")``."""
    return CONFIG_DIR / name
