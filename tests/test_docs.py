"""The manual is tested: ``docs/getting-started.md`` runs as written, every relative link in the README and
``docs/`` resolves, and the command reference is what the parsers say.

The guide's commands run once per session (the ``getting_started`` fixture in ``conftest.py``, shared with
``control demo``'s end-to-end test and the report's bookkeeping check); its run time is that of ``control demo``
plus the few seconds of the steps after it.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from guide import guide_commands

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").rglob("*.md"))]
LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)|!\[[^\]]*\]\(([^)\s]+)\)")
NOT_YET = {"docs/reference/config.md"}  # generated from the config schema by its own change; linked already


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    text = re.sub(r"^```.*?^```", "", page.read_text(encoding="utf-8"), flags=re.S | re.M)
    return {_slug(m.group(1)) for m in re.finditer(r"^#+\s+(.*)$", text, re.M)}


def test_the_guide_has_commands_and_installs_as_the_readme_does() -> None:
    setup, run = guide_commands()
    assert run and run[0].startswith("control demo ")
    readme_install = re.search(r"^python3 -m venv .*$", (ROOT / "README.md").read_text(encoding="utf-8"), re.M)
    assert readme_install and setup and all(readme_install.group(0).startswith(line) for line in setup)


def test_the_extraction_reads_blocks_as_a_user_would() -> None:
    text = "a\n```bash setup\npip install x\n```\n```bash\n# comment\nls -l  # list\necho \\\n  two\n```\n```text\nno\n```\n"
    assert guide_commands(text) == (["pip install x"], ["ls -l", "echo two"])


@pytest.mark.slow
def test_every_command_of_the_guide_runs_in_order(getting_started) -> None:
    folder, ran = getting_started
    _, lines = guide_commands()
    failed = [f"{r.command}: exit {r.code}\n{r.err[-2000:]}" for r in ran if r.code != 0]
    assert not failed, failed[0]
    assert [r.command for r in ran] == lines
    listing = next(r.out for r in ran if r.command.startswith("ls demo/report"))
    assert "report.md" in listing and "metrics.json" in listing and "fig03_coast_speed.png" in listing
    head = next(r.out for r in ran if r.command.startswith("sed -n"))
    assert head.startswith("# Free-floating emulation: coast-phase validation")
    for made in ("my-mockup.yaml", "my-run.csv", "my-run.meta.yaml", "demo/report/report.md"):
        assert (folder / made).is_file(), made
    validate = next(r for r in ran if r.command.startswith("control validate "))
    assert re.search(r"^coast 1 at .*correlation 0\.99\d\d", validate.out, re.M), validate.out


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(page: Path) -> None:
    text = re.sub(r"^```.*?^```", "", page.read_text(encoding="utf-8"), flags=re.S | re.M)
    broken = []
    for m in LINK.finditer(text):
        target = m.group(1) or m.group(2)
        if re.match(r"^[a-z]+:", target):
            continue  # http:, https:, mailto:
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        rel = dest.relative_to(ROOT).as_posix() if dest.is_relative_to(ROOT) else str(dest)
        if rel in NOT_YET and not dest.exists():
            continue
        if not dest.exists():
            broken.append(f"{target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            broken.append(f"{target}: no heading #{anchor}")
    assert not broken, f"{page.relative_to(ROOT)}: " + "; ".join(broken)


def test_the_link_check_catches_a_broken_link(tmp_path: Path) -> None:
    page = tmp_path / "p.md"
    page.write_text("# Title\n[ok](#title) [bad](#nope)\n", encoding="utf-8")
    assert _anchors(page) == {"title"} and _slug("`control run` (the loop)") == "control-run-the-loop"


def test_the_command_reference_is_what_the_parsers_say() -> None:
    from control.cli.reference import commands_markdown

    shipped = (ROOT / "docs" / "reference" / "commands.md").read_text(encoding="utf-8")
    assert shipped == commands_markdown(), "regenerate: python -m control.cli.reference > docs/reference/commands.md"
    for command in ("ident sweep", "ident fit", "ident excite", "control run", "control validate", "control demo",
                    "control view", "control characterize", "control fake-ur"):
        assert f"## `{command}`" in shipped
    assert "--sensor-correction" in shipped and "--assume-servo-model" in shipped

