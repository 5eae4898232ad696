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

from control.config.schema import Record, Section, read
from control.logs import to_plain
from control.yaml_io import load_yaml_or_json
from trajectories.fourier import AXIS_NAMES, ExcitationTrajectory

YAML_SUFFIXES = (".yaml", ".yml")
_AXIS = (Record("a", "sine coefficients, m/s or rad/s"), Record("b", "cosine coefficients, m/s or rad/s"))
TRAJECTORY_FILE = Section("trajectory file", "an excitation trajectory (its values checked by from_dict)", keys=(
    *(Record(name, "written by ident excite") for name in ("format", "version", "duration_s", "period_s", "periods",
                                                          "harmonics", "start_pose", "start_q", "units")),
    Section("coefficients", "per axis: the Fourier coefficients",
            keys=tuple(Section(axis, f"axis {axis}", keys=_AXIS) for axis in AXIS_NAMES)),
    Record("metadata", "the design's figures and options"),
))
"""The keys of a trajectory file: an unknown one is refused at any depth (the values are checked by
:meth:`ExcitationTrajectory.from_dict`)."""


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
    data = load_yaml_or_json(path, "trajectory file (.yaml or .json)")
    if isinstance(data, dict):
        read(TRAJECTORY_FILE, data, str(path), partial=True)
    return ExcitationTrajectory.from_dict(data, str(path))
