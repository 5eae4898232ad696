"""The declarative schema of the project's YAML files, and the one reader that checks a mapping against it.

Every key of every file is declared once, here or in the module of its file kind (:mod:`control.config.mockup`,
:mod:`control.config.robot`, :mod:`control.config.scenario`): its kind (number, whole number, switch, text, array,
section, list of sections, record), unit, range or choices, default, a one-line meaning, and whether ``ident fit``
writes it. :func:`read` checks a mapping against a :class:`Section` and returns the values by key name; the loaders
build the typed objects from those values and add the checks that tie keys together. The reference page of the
manual (``docs/reference/config.md``) is generated from the same declarations (:mod:`control.config.reference`).

Adding a key is one line in its section's ``keys``::

    Number("peak_force", "the push's peak force", "N", default=20.0, lo=0.0, lo_open=True),

and reading it where the loader builds its object (``values["peak_force"]``). A new section is a
``Section(name, meaning, keys)`` placed in its parent's ``keys``. A key nobody declared is refused at any depth,
with the nearest declared key as the fix. Pure: no I/O.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import MISSING, dataclass, fields
from typing import Any, Iterable

import numpy as np

from control.config.errors import ConfigError


class _Required:
    """The default of a key that must be given."""

    def __repr__(self) -> str:
        return "required"


REQUIRED: Any = _Required()
FROM_CLASS: Any = type("FromClass", (), {"__repr__": lambda self: "the class default"})()
"""A default taken from the field of the same name of the section's ``target`` dataclass (declared there once)."""


def _unit(unit: str) -> str:
    return f" ({unit})" if unit else ""


@dataclass(frozen=True)
class Key:
    """One key of a section. ``fit``: ``ident fit`` writes it. ``nullable``: ``null`` is a value (``None``)."""

    name: str
    meaning: str
    unit: str = ""
    default: Any = REQUIRED
    fit: bool = False
    nullable: bool = False

    kind = "value"

    def check(self, value: Any, where: str, path: str) -> Any:
        """The checked value (raises :class:`ConfigError` naming ``path`` and ``where``)."""
        return value

    def describe(self) -> str:
        """The kind and range as the reference page prints them."""
        return self.kind


@dataclass(frozen=True)
class Number(Key):
    """A finite real number within ``[lo, hi]`` (``lo_open``/``hi_open``: the bound itself excluded)."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False

    kind = "number"

    def check(self, value: Any, where: str, path: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
            raise ConfigError(path, where, f"must be a finite number{_unit(self.unit)}, got {value!r}")
        v = float(value)
        if self.lo is not None and (v < self.lo or (self.lo_open and v == self.lo)):
            raise ConfigError(path, where, f"must be {'>' if self.lo_open else '≥'} {self.lo:g}{_unit(self.unit)}, "
                                           f"got {v:g}")
        if self.hi is not None and (v > self.hi or (self.hi_open and v == self.hi)):
            raise ConfigError(path, where, f"must be {'<' if self.hi_open else '≤'} {self.hi:g}{_unit(self.unit)}, "
                                           f"got {v:g}")
        return v

    def describe(self) -> str:
        lo = "" if self.lo is None else f"{'>' if self.lo_open else '≥'} {self.lo:g}"
        hi = "" if self.hi is None else f"{'<' if self.hi_open else '≤'} {self.hi:g}"
        return "number" + (f", {lo}" if lo else "") + (f", {hi}" if hi else "")


@dataclass(frozen=True)
class Integer(Key):
    """A whole number ≥ ``lo`` (and ≤ ``hi``)."""

    lo: int | None = None
    hi: int | None = None

    kind = "whole number"

    def check(self, value: Any, where: str, path: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(path, where, f"must be a whole number, got {value!r}")
        if self.lo is not None and value < self.lo:
            raise ConfigError(path, where, f"must be ≥ {self.lo}, got {value}")
        if self.hi is not None and value > self.hi:
            raise ConfigError(path, where, f"must be ≤ {self.hi}, got {value}")
        return int(value)

    def describe(self) -> str:
        return "whole number" + ("" if self.lo is None else f", ≥ {self.lo}") + ("" if self.hi is None else
                                                                                  f", ≤ {self.hi}")


@dataclass(frozen=True)
class Switch(Key):
    """``true`` or ``false``."""

    kind = "true / false"

    def check(self, value: Any, where: str, path: str) -> bool:
        if not isinstance(value, bool):
            raise ConfigError(path, where, f"must be true or false, got {value!r}")
        return value


@dataclass(frozen=True)
class Text(Key):
    """A string, one of ``choices`` when given."""

    choices: tuple[str, ...] | None = None

    kind = "text"

    def check(self, value: Any, where: str, path: str) -> str:
        if not isinstance(value, str):
            raise ConfigError(path, where, f"must be a string, got {value!r}")
        if self.choices is not None and value not in self.choices:
            raise ConfigError(path, where, f"must be one of {sorted(self.choices)}, got {value!r}")
        return value

    def describe(self) -> str:
        return "one of " + ", ".join(f"`{c}`" for c in self.choices) if self.choices else "text"


@dataclass(frozen=True)
class Array(Key):
    """Finite numbers of one of ``shapes`` (the first whose rank matches the value's; ``null_entries``: a ``null``
    entry is NaN, "not determined")."""

    shapes: tuple[tuple[int, ...], ...] = ((3,),)
    null_entries: bool = False

    kind = "array"

    def check(self, value: Any, where: str, path: str) -> np.ndarray:
        shape = next((s for s in self.shapes if len(s) == np.ndim(value)), self.shapes[0]) \
            if not isinstance(value, (str, bytes, dict)) else self.shapes[0]
        try:
            if self.null_entries:
                arr = np.array([[np.nan if v is None else float(v) for v in row] for row in value], dtype=float)
            else:
                arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            if self.null_entries:
                raise ConfigError(path, where, f"must be a {'×'.join(map(str, shape))} list of numbers or null") \
                    from None
            raise ConfigError(path, where, f"must be numbers of shape {shape}{_unit(self.unit)}, got {value!r}") \
                from None
        if arr.shape != shape:
            raise ConfigError(path, where, f"must have shape {shape}{_unit(self.unit)}, got shape {arr.shape}")
        if not self.null_entries and not np.all(np.isfinite(arr)):
            raise ConfigError(path, where, "must hold finite numbers only")
        return arr

    def describe(self) -> str:
        return " or ".join("×".join(map(str, s)) for s in self.shapes) + " numbers" + \
            (" (null: not determined)" if self.null_entries else "")


@dataclass(frozen=True)
class Record(Key):
    """A record a command writes (provenance, a fit's summary): any content, kept as read, never a setting."""

    default: Any = None

    kind = "record"

    def describe(self) -> str:
        return "record (kept as written)"


@dataclass(frozen=True)
class Section(Key):
    """A mapping of declared keys. Absent, it reads as ``{}`` (every key at its default) unless ``nullable``, then
    as ``None``. ``target``: the dataclass whose field defaults the ``FROM_CLASS`` keys take."""

    keys: tuple[Key, ...] = ()
    target: type | None = None
    default: Any = None

    kind = "section"

    def key(self, name: str) -> Key:
        """The declared key ``name``."""
        for k in self.keys:
            if k.name == name:
                return k
        raise KeyError(f"{self.name} declares no key {name!r}")

    def default_of(self, key: Key) -> Any:
        """``key``'s default, the ``target`` field's when declared ``FROM_CLASS``."""
        if key.default is not FROM_CLASS:
            return key.default
        assert self.target is not None, f"{self.name}.{key.name}: FROM_CLASS needs a target dataclass"
        f = next(f for f in fields(self.target) if f.name == key.name)
        if f.default is not MISSING:
            return f.default
        return f.default_factory()  # type: ignore[misc]

    def check(self, value: Any, where: str, path: str) -> dict[str, Any]:
        return read(self, value, path, where)


@dataclass(frozen=True)
class Items(Key):
    """A list of mappings, each checked against ``item`` (``single``: one mapping alone is a list of one)."""

    item: Section = Section("item", "")
    each: str = "mappings"
    single: bool = False
    default: Any = ()

    kind = "list"

    def check(self, value: Any, where: str, path: str) -> list[dict[str, Any]]:
        if isinstance(value, dict) and self.single:
            return [read(self.item, value, path, where)]
        if not isinstance(value, list):
            raise ConfigError(path, where, f"must be {self.each} or a list of them" if self.single else
                              f"must be a list of {self.each}")
        return [read(self.item, item, path, f"{where}[{i}]") for i, item in enumerate(value)]

    def describe(self) -> str:
        return "list" + (" (or one mapping)" if self.single else "")


def _fill(key: Key) -> str:
    """How to give a required key."""
    if isinstance(key, Number):
        return f"add `{key.name}:` with a number{_unit(key.unit)}"
    if isinstance(key, Array):
        return f"give a list of shape {key.shapes[0]}{_unit(key.unit)}"
    return f"add `{key.name}:`"


def nearest(name: str, known: Iterable[str]) -> str:
    """How to fix an unknown key: the nearest declared one (difflib's ratio ≥ 0.6), and the declared ones."""
    known = sorted(known)
    close = difflib.get_close_matches(name, known, n=1)
    head = f"did you mean `{close[0]}`? " if close else ""
    return head + f"known keys here: {', '.join(known)}"


def read(section: Section, data: Any, path: str, where: str = "", partial: bool = False) -> dict[str, Any]:
    """``data`` checked against ``section``: every declared key's value (its default when absent), by name.

    Unknown keys are refused first (a misspelt key is the likeliest cause of any other error). ``partial``: absent
    keys are left out instead of defaulted or required (a sidecar's subset of a config).
    """
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(path, where or "(top level)", f"must be a mapping, got {type(data).__name__}")
    names = {k.name for k in section.keys}
    unknown = sorted((str(k) for k in data if k not in names))
    if unknown:
        raise ConfigError(path, f"{where}.{unknown[0]}" if where else unknown[0], "unknown key",
                          nearest(unknown[0], names))
    out: dict[str, Any] = {}
    for key in section.keys:
        at = f"{where}.{key.name}" if where else key.name
        value = data.get(key.name, None)
        if value is None and key.name in data and (key.nullable or isinstance(key, Record)):
            out[key.name] = None
            continue
        if value is None and key.name in data and not isinstance(key, (Section, Items)) and not partial:
            raise ConfigError(path, at, "is required", _fill(key))
        if value is None:
            if partial:
                continue
            default = section.default_of(key)
            if default is REQUIRED:
                raise ConfigError(path, at, "is required", _fill(key))
            if isinstance(key, Section) and not (key.nullable and default is None):
                out[key.name] = read(key, {}, path, at)
            elif default is None or isinstance(key, (Record, Items)):
                out[key.name] = default if not isinstance(key, Items) else []
            else:
                out[key.name] = key.check(default, at, path)
            continue
        out[key.name] = key.check(value, at, path)
    return out


def walk(section: Section, prefix: str = "") -> Iterable[tuple[str, Section, Key]]:
    """Every key under ``section`` with its dotted path (``[]`` after a list), depth first."""
    for key in section.keys:
        at = f"{prefix}.{key.name}" if prefix else key.name
        yield at, section, key
        if isinstance(key, Section):
            yield from walk(key, at)
        elif isinstance(key, Items):
            yield from walk(key.item, at + "[]")
