"""The product speaks of the product: no development bookkeeping in what is shipped.

Shipped: the packages (code, comments, docstrings), the YAML configs, ``docs/``, ``README.md`` and ``benchmarks/``,
and what the commands write: the validation report of ``control demo`` (``report.md``, ``metrics.json``) and the
guide's command output. None may carry an issue number (``issue 17``, ``issues 8 and 16``, ``#12``), a ``§`` (the
project's pages are linked, not numbered), a pointer outside the repository (``shared/docs``), or a "was / now"
history phrase. History goes in ``CHANGELOG.md`` and the commit messages; dated, measured figures in
``docs/results.md`` (both exempt from the date rule only). Citations of outside work stay, named as such: another
project's issue is written ``<project> GitHub issue N`` (e.g. ``Universal_Robots_ROS_Driver GitHub issue 269``).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHIPPED_DIRS = ("trajectories", "ident", "control", "configs", "docs", "benchmarks")
SHIPPED_SUFFIXES = {".py", ".yaml", ".yml", ".md", ".toml", ".txt"}
HISTORY_PAGES = {"CHANGELOG.md", "docs/results.md"}

PATTERNS = {
    "issue number": re.compile(r"(?<!GitHub )\bissues?\s*#?\d+|(?<![\w&])#\d+\b|\bissues? \d+'s\b", re.I),
    "section sign": re.compile(r"§"),
    "pointer outside the repository": re.compile(r"shared/(docs|reference)|ur-hardware-facts|rtde-loopback\.md"),
    "was/now history": re.compile(
        r"\(was [^)\d]{0,20}\d|\bwas \d[^.;]{0,30}\bnow\b|\bnow \d[^.;]{0,30}\(was\b|\bused to (do|be|give|take)\b"
        r"|\bbefore this (session|change|model|fix)\b|\bthis session\b|\buntil 20\d\d-\d\d-\d\d\b", re.I),
}
DATE = re.compile(r"\b20\d\d-[01]\d-[0-3]\d\b")


def shipped_files() -> list[Path]:
    files = [ROOT / "README.md"]
    for folder in SHIPPED_DIRS:
        files += [p for p in sorted((ROOT / folder).rglob("*")) if p.is_file() and p.suffix in SHIPPED_SUFFIXES]
    return [p for p in files if p.exists()]


def findings(text: str, where: str, *, dates: bool) -> list[str]:
    found = []
    for n, line in enumerate(text.splitlines(), 1):
        for what, rx in PATTERNS.items():
            m = rx.search(line)
            if m:
                found.append(f"{where}:{n}: {what}: {m.group(0)!r} in {line.strip()[:120]!r}")
        if dates and DATE.search(line):
            found.append(f"{where}:{n}: date stamp: {line.strip()[:120]!r}")
    return found


def test_the_patterns_catch_what_they_are_for() -> None:
    bad = ["# issue 17: the switch", "(issue 15 §2; ...)", "Push-phase fidelity (issues 8 and 16)", "see #12",
           "the switch is now 3.8 µs (was 45 µs quiet)", "a Ctrl-C used to do both", "Before this session's changes",
           "until 2026-12-14 a sweep was late", "shared/docs/conventions.md", "issue 8's pushes"]
    good = ["the paper's Section 2.3", "Universal_Robots_ROS_Driver GitHub issue 269", "it was pushed and released",
            "the bias was calibrated at rest", "(was the mock-up pushed and released?)", "docs/reference/conventions.md", "colour #ff0000"]
    assert all(findings(line, "t", dates=False) for line in bad), [b for b in bad if not findings(b, "t", dates=False)]
    assert not [g for g in good if findings(g, "t", dates=False)]
    assert findings("measured on 2026-12-22", "t", dates=True) and not findings("measured on 2026-12-22", "t", dates=False)


def test_shipped_files_carry_no_bookkeeping() -> None:
    found: list[str] = []
    for path in shipped_files():
        rel = path.relative_to(ROOT).as_posix()
        found += findings(path.read_text(encoding="utf-8"), rel, dates=rel not in HISTORY_PAGES and path.suffix != ".py")
    assert not found, f"{len(found)} lines of development bookkeeping:\n" + "\n".join(found[:40])


@pytest.mark.slow
def test_the_demo_report_and_the_guide_output_carry_no_bookkeeping(getting_started) -> None:
    folder, ran = getting_started
    reports = sorted(folder.rglob("report.md")) + sorted(folder.rglob("metrics.json"))
    assert reports, "the guide wrote no report"
    found: list[str] = []
    for path in reports:
        found += findings(path.read_text(encoding="utf-8"), str(path.relative_to(folder)), dates=False)
    for r in ran:
        found += findings(r.out + r.err, r.command, dates=False)
    assert not found, "\n".join(found[:40])
