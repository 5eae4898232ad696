"""The project's one YAML reader (configs, scenarios, priors, sidecars, saved trajectories). Does file I/O.

Stricter than ``yaml.safe_load`` in three ways a user editing a file by hand needs:

- a key written twice in one mapping is refused (``safe_load`` keeps the last one silently);
- nesting deeper than :data:`MAX_DEPTH` levels is refused before Python's recursion limit is reached;
- every failure (unreadable file, not UTF-8 text, a syntax error) is one :class:`YamlFileError` whose message is one
  line: the file, the line and column where known, what is wrong and how to fix it.

Callers wrap the error into their own kind (``ConfigError``, ``LogError``) so the CLIs report it as bad input.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml

MAX_DEPTH = 64
"""Deepest nesting of mappings and lists accepted; the project's files use at most 4."""


class YamlFileError(ValueError):
    """A YAML file cannot be read. ``line`` and ``column`` are 1-based (0 when unknown)."""

    def __init__(self, path: str | Path, problem: str, fix: str = "", line: int = 0, column: int = 0) -> None:
        self.path, self.problem, self.fix, self.line, self.column = str(path), problem, fix, line, column
        where = f"{path}: line {line}, column {column}: " if line else f"{path}: "
        super().__init__(where + problem + (f" ({fix})" if fix else ""))

    @property
    def located_problem(self) -> str:
        """The problem with its line and column, without the path (for callers that print the path themselves)."""
        return (f"line {self.line}, column {self.column}: " if self.line else "") + self.problem


class _StrictLoader(yaml.SafeLoader):
    """``SafeLoader`` that refuses duplicate keys and nesting deeper than :data:`MAX_DEPTH`."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:  # noqa: D102 - PyYAML hook
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise yaml.composer.ComposerError(None, None, f"nested deeper than {MAX_DEPTH} levels",
                                                  self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:  # noqa: D102 - PyYAML hook
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, Any] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:  # an unhashable key: the base constructor reports it
                    continue
                if first is not None:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key!r} (first at line {first.line + 1})", key_node.start_mark)
                seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)


def parse_yaml(text: str, source: str | Path) -> Any:
    """Parse YAML text strictly; ``source`` names it in the error."""
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        problem = exc.problem or exc.context or "invalid YAML"
        if exc.context and exc.problem and "duplicate" not in problem:
            problem = f"{exc.context}: {problem}"
        line, column = (mark.line + 1, mark.column + 1) if mark is not None else (0, 0)
        raise YamlFileError(source, f"not valid YAML: {' '.join(problem.split())}", "fix the syntax there",
                            line, column) from None
    except yaml.YAMLError as exc:  # ReaderError (control characters) and the like carry no mark
        raise YamlFileError(source, f"not valid YAML: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise YamlFileError(source, f"nested deeper than {MAX_DEPTH} levels", "is this the right file?") from None


def read_text(path: str | Path, what: str = "YAML file") -> str:
    """The UTF-8 text of ``path``; an unreadable or binary file is a :class:`YamlFileError`."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise YamlFileError(p, "file not found", "check the path") from None
    except IsADirectoryError:
        raise YamlFileError(p, "is a directory", f"give a {what}") from None
    except PermissionError:
        raise YamlFileError(p, "cannot be read: permission denied", "check the file's permissions") from None
    except OSError as exc:
        raise YamlFileError(p, f"cannot be read: {exc.strerror or exc}") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise YamlFileError(p, f"is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})",
                            f"is this the right file? a {what} is UTF-8 text") from None


def load_yaml(path: str | Path, what: str = "YAML file") -> Any:
    """Read and parse one YAML file strictly (see the module docstring); ``what`` names the kind in messages."""
    return parse_yaml(read_text(path, what), path)


def load_yaml_or_json(path: str | Path, what: str) -> Any:
    """A data file the project writes as YAML or JSON (a saved trajectory): JSON for ``.json``, else YAML.

    JSON is not read as YAML: YAML 1.1 takes JSON's ``1e-05`` for a string.
    """
    text = read_text(path, what)
    if Path(path).suffix.lower() != ".json":
        return parse_yaml(text, path)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise YamlFileError(path, f"invalid JSON: {exc.msg}", "fix the syntax there", exc.lineno, exc.colno) from None
