"""The excitation trajectory file: :class:`~trajectories.fourier.ExcitationTrajectory` saved as YAML or JSON.

Does file I/O. The content is :meth:`ExcitationTrajectory.to_dict` (format tag, timing, start pose and joints,
coefficients per axis, design metadata), made numpy-free by :func:`control.logs.to_plain`; loading reads it with
the project's strict YAML/JSON reader and validates it with :meth:`ExcitationTrajectory.from_dict` (rest at both
ends included).
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from control.logs import to_plain
from control.yaml_io import load_yaml_or_json
from trajectories.fourier import ExcitationTrajectory

YAML_SUFFIXES = (".yaml", ".yml")


def save_excitation(trajectory: ExcitationTrajectory, path: str | Path) -> Path:
    """Write ``trajectory`` as YAML (``.yaml``/``.yml``) or JSON (anything else); returns the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    data = to_plain(trajectory.to_dict())
    if p.suffix.lower() in YAML_SUFFIXES:
        p.write_text(yaml.safe_dump(data, sort_keys=False, allow_unicode=True), encoding="utf-8")
    else:
        p.write_text(json.dumps(data, indent=1), encoding="utf-8")
    return p


def load_excitation(path: str | Path) -> ExcitationTrajectory:
    """Read a file written by :func:`save_excitation` through the strict reader
    (:func:`control.yaml_io.load_yaml_or_json`); ``ValueError`` naming the file when it is not one."""
    return ExcitationTrajectory.from_dict(load_yaml_or_json(path, "trajectory file (.yaml or .json)"), str(path))
