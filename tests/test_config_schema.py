"""The config schema: every key declared once, unknown keys refused at any depth of every file kind with the
nearest declared key as the fix, loaders that take a mapping as they take a file, and the reference page that is
the schema's own."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any, Callable

import pytest
import yaml

from control.cli import main as control_main
from control.config import ConfigError, load_mockup, load_robot_limits, load_scenario, mockup_to_dict
from control.config.mockup import CONTROLLER, PUSH_PHASE
from control.config.reference import FILES, page
from control.config.scenario import ARM, SENSOR
from control.config.schema import FROM_CLASS, Section, walk

ROOT = Path(__file__).resolve().parents[1]
SCENARIO_FILE = ROOT / "configs" / "scenarios" / "grasp_x.yaml"


def _data(path: Path) -> dict[str, Any]:
    return yaml.safe_load(path.read_text(encoding="utf-8"))


def _typo(data: dict[str, Any], where: str, wrong: str, value: Any) -> dict[str, Any]:
    """``data`` with the key ``wrong`` added in the mapping at dotted path ``where`` (``name[0]``: first item)."""
    node: Any = data
    for part in filter(None, where.split(".")):
        name, _, index = part.partition("[")
        node = node.setdefault(name, {}) if not index else node[name][int(index[:-1])]
    node[wrong] = value
    return data


MOCKUP_CASES = [("payload", "masss", 7.0, "mass"), ("payload", "units", "g", None),
                ("controller", "dampnig", 3.0, None), ("controller.push_phase", "lead_step", 1.0, "lead_steps")]
SCENARIO_CASES = [("sensor.resonance", "forse", 1.0, "force"), ("pushes[0]", "forc", [1, 0, 0], "force"),
                  ("payload_change", "mas", 1.0, "mass"), ("arm", "stifness", [1] * 6, "stiffness"),
                  ("servo", "bandwith_hz", 20.0, "bandwidth_hz"), ("sensor.crosstalk", "term", [], "terms"),
                  ("", "seeed", 3, "seed")]
ROBOT_CASES = [("workspace", "mn", [0, 0, 0], "min"), ("", "max_tcp_sped", 0.4, "max_tcp_speed")]


def _refused(load: Callable[[Path], Any], path: Path, where: str, wrong: str, nearest: str | None) -> None:
    with pytest.raises(ConfigError) as err:
        load(path)
    assert err.value.key == (f"{where}.{wrong}" if where else wrong) and err.value.problem == "unknown key"
    assert str(path) in str(err.value)
    if nearest is not None:
        assert f"did you mean `{nearest}`?" in err.value.fix


@pytest.mark.parametrize("where, wrong, value, nearest", MOCKUP_CASES)
def test_unknown_mockup_keys_are_refused_at_any_depth(tmp_path: Path, where: str, wrong: str, value: Any,
                                                      nearest: str | None) -> None:
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump(_typo(mockup_to_dict(load_mockup()), where, wrong, value)))
    _refused(load_mockup, p, where, wrong, nearest)


@pytest.mark.parametrize("where, wrong, value, nearest", SCENARIO_CASES)
def test_unknown_scenario_keys_are_refused_at_any_depth(tmp_path: Path, where: str, wrong: str, value: Any,
                                                        nearest: str | None) -> None:
    data = _data(SCENARIO_FILE)
    data.setdefault("pushes", [{"start_s": 1.0, "duration_s": 0.5, "force": [1, 0, 0]}])
    data.setdefault("sensor", {}).setdefault("crosstalk", {})
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(_typo(data, where, wrong, value)))
    _refused(load_scenario, p, where, wrong, nearest)


@pytest.mark.parametrize("where, wrong, value, nearest", ROBOT_CASES)
def test_unknown_robot_keys_are_refused_at_any_depth(tmp_path: Path, where: str, wrong: str, value: Any,
                                                     nearest: str | None) -> None:
    p = tmp_path / "r.yaml"
    p.write_text(yaml.safe_dump(_typo(_data(ROOT / "configs" / "robot.yaml"), where, wrong, value)))
    _refused(load_robot_limits, p, where, wrong, nearest)


def test_a_misspelt_payload_key_stops_control_run_with_one_line(tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "m.yaml"
    cfg.write_text(yaml.safe_dump(_typo(mockup_to_dict(load_mockup()), "payload", "masss", 7)))
    log = tmp_path / "run.csv"
    code = control_main(["run", "--config", str(cfg), "--log", str(log), "--duration", "0.1"])
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and "payload.masss: unknown key" in lines[0] and "`mass`" in lines[0]
    assert not log.exists()


def test_a_mapping_loads_as_its_file_and_is_named_in_errors(tmp_path: Path) -> None:
    data = _data(SCENARIO_FILE)
    from_dict, from_file = load_scenario(data, where="test scenario"), load_scenario(SCENARIO_FILE)
    assert from_dict.payload_changes[0].body.mass == from_file.payload_changes[0].body.mass
    assert (from_dict.sensor.bias == from_file.sensor.bias).all() and from_dict.seed == from_file.seed
    assert [p.start_s for p in from_dict.pushes] == [p.start_s for p in from_file.pushes]
    assert from_dict.path is None and from_file.path == SCENARIO_FILE
    with pytest.raises(ConfigError) as err:
        load_mockup(_typo(mockup_to_dict(load_mockup()), "controller", "rate", 125.0), where="sidecar config")
    assert str(err.value).startswith("sidecar config: controller.rate: unknown key")


@pytest.mark.parametrize("section", [CONTROLLER, PUSH_PHASE, SENSOR, ARM], ids=lambda s: s.name)
def test_a_class_backed_section_and_its_class_name_the_same_keys(section: Section) -> None:
    """A key whose default is its dataclass field's names one; every field of the class is a key or a section the
    loader builds from others (the sensor's artefacts)."""
    assert section.target is not None
    names = {f.name for f in fields(section.target)} - {"artefacts"}
    declared = {k.name for k in section.keys}
    assert {k.name for k in section.keys if k.default is FROM_CLASS} <= names <= declared


def test_every_key_has_a_meaning_and_the_reference_page_is_the_schema() -> None:
    for _, _, root in FILES:
        assert all(key.meaning for _, _, key in walk(root))
    committed = (ROOT / "docs" / "reference" / "config.md").read_text(encoding="utf-8")
    assert committed == page(), "regenerate: python -m control.config.reference > docs/reference/config.md"
