"""Shipped YAML files: the mock-up (Table 1 defaults), robot limits and simulator scenarios.

This package holds data only (and, standard library only, the files' paths and the names their keys take, so the
command lines' parsers need nothing heavier); the one loader for these files is :mod:`control.config`.
"""

from pathlib import Path

CONFIG_DIR: Path = Path(__file__).resolve().parent
SCENARIO_DIR: Path = CONFIG_DIR / "scenarios"
DEFAULT_MOCKUP: Path = CONFIG_DIR / "mockup.yaml"
DEFAULT_ROBOT: Path = CONFIG_DIR / "robot.yaml"
DEFAULT_SCENARIO: Path = SCENARIO_DIR / "default.yaml"
SERVO_AXES = ("x", "y", "z", "rx", "ry", "rz")
"""Axes a servo response is measured on: translations along and rotations about the world axes."""
ENGINES = ("kinematic", "mujoco")
"""Simulator engines: the kinematic servo model (default) or the dynamic MuJoCo arm."""


def shipped(name: str) -> Path:
    """Path of a shipped config file, e.g. ``shipped("mockup.yaml")``."""
    return CONFIG_DIR / name
