"""The config error and the reading of a config's source (a file, or a mapping already read). Reads files.

:class:`ConfigError` is the one error of every config, scenario and robot file: the file, the key path, what is
wrong and how to fix it, on one line (the CLIs print it and exit 2).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from control.yaml_io import YamlFileError, load_yaml

ConfigSource = str | Path | Mapping[str, Any]
"""What a loader takes: a file's path, or the mapping of one (a sidecar's ``config``, a test's dict)."""


class ConfigError(ValueError):
    """A config file is missing, unreadable, or has a bad value. The message says where and how to fix it."""

    def __init__(self, path: str | Path, key: str, problem: str, fix: str = "") -> None:
        self.path, self.key, self.problem, self.fix = str(path), key, problem, fix
        where = f"{path}: {key}: " if key else f"{path}: "
        super().__init__(where + problem + (f" ({fix})" if fix else ""))


def read_source(source: ConfigSource, where: str = "(mapping)") -> tuple[Path | None, str, Any]:
    """``(path or None, the name errors give, the data)``; ``where`` names a mapping in errors."""
    if isinstance(source, Mapping):
        return None, where, dict(source)
    p = Path(source)
    if not p.exists():
        raise ConfigError(p, "", "file not found", "check the path, or omit the option to use the shipped default")
    try:
        return p, str(p), load_yaml(p, "config file")
    except YamlFileError as exc:
        raise ConfigError(p, "", exc.located_problem, exc.fix) from None
