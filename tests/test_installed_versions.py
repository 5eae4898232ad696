"""The environment the tests run in is the one CI ran: every package pinned in ``constraints.txt`` is installed at
its pinned version, and every pin satisfies the ranges ``pyproject.toml`` declares. A new release that a fresh
install would take (and that may change results) then shows as a failing test naming the package, not as a
puzzling difference in a figure."""

from __future__ import annotations

import importlib.metadata as md
import re
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
FIX = "install the tested versions: pip install -c constraints.txt -e '.[test,view]'"


def pins() -> dict[str, str]:
    out: dict[str, str] = {}
    for line in (ROOT / "constraints.txt").read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            m = re.fullmatch(r"([A-Za-z0-9_.\-]+)==([^\s;]+)", line)
            assert m, f"constraints.txt: {line!r} is not NAME==VERSION"
            out[canonicalize_name(m.group(1))] = m.group(2)
    return out


def declared() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    reqs = list(project["dependencies"])
    for extra in ("test", "view"):
        reqs += project["optional-dependencies"][extra]
    return [Requirement(r) for r in reqs]


def test_every_declared_dependency_is_pinned_within_its_range() -> None:
    pinned = pins()
    for req in declared():
        name = canonicalize_name(req.name)
        assert name in pinned, f"{req.name} is declared in pyproject.toml but not pinned in constraints.txt"
        assert req.specifier.contains(pinned[name], prereleases=True), \
            f"constraints.txt pins {req.name}=={pinned[name]}, outside pyproject.toml's {req.specifier}"


def test_installed_versions_are_the_pinned_ones() -> None:
    direct = {canonicalize_name(r.name) for r in declared()}
    drift: list[str] = []
    for name, version in pins().items():
        try:
            installed = md.version(name)
        except md.PackageNotFoundError:
            if name in direct:
                drift.append(f"{name} not installed (pinned {version})")
            continue  # a transitive pin another platform or Python does not need
        if installed != version:
            drift.append(f"{name} {installed} (pinned {version})")
    assert not drift, "the environment left constraints.txt: " + ", ".join(drift) + f"; {FIX}"
