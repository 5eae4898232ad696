"""The config reference page, generated from the schema: ``python -m control.config.reference > docs/reference/config.md``.

One table per file kind (:data:`FILES`), one row per key with its dotted path (``[]``: each item of a list), kind and
range, unit, default, whether ``ident fit`` writes it, and its meaning. :func:`page` is pure; ``__main__`` prints it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from control.config.mockup import MOCKUP
from control.config.robot import ROBOT
from control.config.scenario import SCENARIO
from control.config.schema import REQUIRED, Items, Key, Record, Section, walk

FILES: tuple[tuple[str, str, Section], ...] = (
    ("Mock-up and controller", "`configs/mockup.yaml`, `control run --config`, `ident fit --out`", MOCKUP),
    ("Robot", "`configs/robot.yaml`, `--limits`", ROBOT),
    ("Simulator scenario", "`configs/scenarios/*.yaml`, `--scenario`", SCENARIO),
)


def _default(section: Section, key: Key) -> str:
    if isinstance(key, (Section, Items)):
        return ""
    value = section.default_of(key)
    if value is REQUIRED:
        return "required"
    if value is None:
        return "none" if not isinstance(key, Record) else ""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, tuple):
        value = list(value)
    if isinstance(value, bool):
        return "`true`" if value else "`false`"
    if isinstance(value, float):
        return f"`{value:g}`"
    return f"`{value!r}`" if isinstance(value, str) else f"`{_short(value)}`"


def _short(value: Any) -> str:
    if isinstance(value, list):
        if value and all(isinstance(v, list) for v in value) and len({repr(v) for v in value}) == 1:
            return f"{len(value)} × {_short(value[0])}"
        return "[" + ", ".join(_short(v) for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


def table(root: Section) -> list[str]:
    """The rows of one file kind's table."""
    rows = ["| key | kind | unit | default | fit | meaning |", "| --- | --- | --- | --- | --- | --- |"]
    for path, section, key in walk(root):
        kind = key.describe() + (", or null" if key.nullable else "")
        meaning = key.meaning.replace("|", "\\|")  # a norm's bars would end the cell
        rows.append(f"| `{path}` | {kind} | {key.unit} | {_default(section, key)} | {'yes' if key.fit else ''} "
                    f"| {meaning} |")
    return rows


def page() -> str:
    """The whole reference page (Markdown)."""
    out = ["# Config files: every key", "",
           "Generated from the schema (`control/config/`) by `python -m control.config.reference > "
           "docs/reference/config.md`; a test fails when this page and the schema differ.", "",
           "Every key not listed here is refused, at any depth, with the nearest listed one as the fix. *fit*: "
           "`ident fit` writes the key. `[]`: each item of a list. A *record* is written by a command and kept "
           "as written, never read as a setting. Units: SI, frames as in the conventions (`{T}` the tool flange, "
           "world `{W}`).", ""]
    for title, files, root in FILES:
        out += [f"## {title}", "", f"{root.meaning[0].upper()}{root.meaning[1:]} ({files}).", ""]
        out += table(root) + [""]
    return "\n".join(out)


if __name__ == "__main__":
    print(page(), end="")
