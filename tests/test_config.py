"""The config loader: defaults match Table 1, bad files give one precise error, rates rescale physically."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from control.config import (
    ConfigError,
    ControllerParams,
    load_mockup,
    load_robot_limits,
    load_scenario,
    mockup_to_dict,
    write_yaml_atomic,
)


def test_shipped_mockup_is_table_1() -> None:
    cfg = load_mockup()
    assert cfg.payload.mass == 7.148
    np.testing.assert_allclose(cfg.payload.com, [0.1228, -0.0145, -0.0142])
    np.testing.assert_allclose(np.diag(cfg.payload.inertia), [0.384, 0.505, 0.290])
    c = cfg.controller
    assert (c.rate_hz, c.translational_damping, c.translational_decay, c.rotational_decay) == (125, 3.0, 0.9998, 0.970)
    assert (c.force_deadband, c.torque_deadband, c.confirmation_steps) == (2.5, 0.20, 8)
    assert (c.servo_lookahead, c.servo_gain) == (0.05, 500)


def test_round_trip_through_yaml(tmp_path: Path) -> None:
    cfg = load_mockup()
    out = tmp_path / "m.yaml"
    write_yaml_atomic(out, mockup_to_dict(cfg))
    again = load_mockup(out)
    assert again.controller == cfg.controller
    np.testing.assert_array_equal(again.payload.inertia, cfg.payload.inertia)


def _write(tmp_path: Path, data: dict) -> Path:
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize(
    "mutate, key, words",
    [
        (lambda d: d["payload"].update(mass=-1.0), "payload.mass", "must be >"),
        (lambda d: d["payload"].update(com=[122.8, -14.5, -14.2]), "payload.com", "metres"),
        (lambda d: d["payload"].update(inertia=[[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.5]]), "payload.inertia", "consistent"),
        (lambda d: d["controller"].update(translational_decay=1.2), "controller.translational_decay", "≤ 1"),
        (lambda d: d["controller"].update(servo_gain=50), "controller.servo_gain", "≥ 100"),
        (lambda d: d["controller"].update(dampnig=3.0), "controller.dampnig", "unknown key"),
        (lambda d: d["controller"].update(confirmation_steps=2.5), "controller.confirmation_steps", "whole number"),
        (lambda d: d["controller"]["push_phase"].update(source="model"), "controller.push_phase.source", "one of"),
        (lambda d: d["controller"]["push_phase"].update(residual_drag=-8.0), "controller.push_phase.residual_drag",
         "≥ 0"),
        (lambda d: d["controller"]["push_phase"].update(lead=1.0), "controller.push_phase.lead", "unknown key"),
    ],
)
def test_bad_mockup_values_name_the_key(tmp_path: Path, mutate, key: str, words: str) -> None:
    data = mockup_to_dict(load_mockup())
    mutate(data)
    with pytest.raises(ConfigError) as err:
        load_mockup(_write(tmp_path, data))
    assert err.value.key == key
    assert words in str(err.value)
    assert str(tmp_path / "bad.yaml") in str(err.value)


def test_missing_and_invalid_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="file not found"):
        load_mockup(tmp_path / "nope.yaml")
    p = tmp_path / "broken.yaml"
    p.write_text("payload: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_mockup(p)


def test_bad_scenarios(tmp_path: Path) -> None:
    base = yaml.safe_load(Path(load_scenario().path).read_text())
    bad_fault = dict(base, faults=[{"type": "meteor", "start_s": 1.0}])
    with pytest.raises(ConfigError) as err:
        load_scenario(_write(tmp_path, bad_fault))
    assert err.value.key == "faults[0].type"
    bad_push = dict(base, pushes=[{"start_s": 1.0, "duration_s": 0.0, "force": [1, 0, 0]}])
    with pytest.raises(ConfigError) as err:
        load_scenario(_write(tmp_path, bad_push))
    assert err.value.key == "pushes[0].duration_s"
    bad_sensor = dict(base, sensor={"force_noise_std": -0.3})
    with pytest.raises(ConfigError) as err:
        load_scenario(_write(tmp_path, bad_sensor))
    assert err.value.key == "sensor.force_noise_std"


def test_rate_rescaling_keeps_physical_behaviour() -> None:
    """Conventions: λ_f = λ_125^(125/f), α_f = 1 − (1 − α_125)^(125/f), steps cover the same 64 ms."""
    p125 = ControllerParams()
    p500 = p125.at_rate(500.0)
    # One second of pure decay at either rate removes the same fraction of velocity.
    assert math.isclose(p500.translational_decay**500, p125.translational_decay**125, rel_tol=1e-12)
    assert math.isclose(p500.rotational_decay**500, 0.970**125, rel_tol=1e-12)
    # An EMA step response after 1 s is the same.
    assert math.isclose((1 - p500.force_ema_alpha) ** 500, (1 - 0.06) ** 125, rel_tol=1e-12)
    assert p500.confirmation_steps * p500.dt == pytest.approx(8 / 125)
    assert p500.bias_samples * p500.dt == pytest.approx(4.0)
    back = p500.at_rate(125.0)
    assert math.isclose(back.rotational_decay, 0.970, rel_tol=1e-12)


def test_params_for_a_rate_are_used_as_written_at_their_own_rate() -> None:
    """The one rule of the loop, the replay and the fit: a config written at the loop rate is not re-derived (a
    round trip through another rate would change its last digits), any other rate is rescaled."""
    p500 = ControllerParams().at_rate(500.0)
    assert p500.for_rate(500.0) is p500
    assert p500.for_rate(500.2) is p500  # within 1e-3: the same rate
    p125 = p500.for_rate(125.0)
    assert p125.rate_hz == 125.0
    assert math.isclose(p125.translational_decay**125, p500.translational_decay**500, rel_tol=1e-12)


def test_robot_limits_home_inside_workspace() -> None:
    from trajectories.ur10e import UR10eModel

    limits = load_robot_limits()
    _, p = UR10eModel().fk(limits.home_q)
    assert limits.in_workspace(p)


def test_atomic_write_keeps_backup_and_never_half_writes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "c.yaml"
    target.write_text("old: 1\n")
    backup = write_yaml_atomic(target, {"new": 2})
    assert yaml.safe_load(target.read_text()) == {"new": 2}
    assert backup is not None and yaml.safe_load(backup.read_text()) == {"old": 1}

    import os

    def boom(*_a, **_k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        write_yaml_atomic(target, {"newer": 3})
    assert yaml.safe_load(target.read_text()) == {"new": 2}
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_push_phase_options_reach_the_improved_pipeline(tmp_path: Path) -> None:
    """Each improvement of the push phase is its own config key; null EMA gains fall back as documented; a file
    without the section gets the improved defaults; the shipped file holds those defaults."""
    from control.law.push_phase.settings import CompensationSettings

    assert load_mockup().controller.push_phase == ControllerParams().push_phase
    data = mockup_to_dict(load_mockup())
    data["controller"].update(inertial_compensation=True, ema_reset_unconfirmed=False)
    data["controller"]["push_phase"].update(lead_steps=1.0, impulse_gate=False, contact_ema_gain=None,
                                            torque_ema_gain=None, residual_drag=8.0, com_referenced_torque=False)
    settings = CompensationSettings.from_params(load_mockup(_write(tmp_path, data)).controller)
    assert (settings.measured_lead, settings.impulse_gate, settings.residual_drag) == (1.0, False, 8.0)
    assert settings.contact_ema_gain is None and settings.torque_ema_gain is None
    assert settings.com_referenced_torque is False and settings.source == "measured"
    del data["controller"]["push_phase"]
    assert CompensationSettings.from_params(load_mockup(_write(tmp_path, data)).controller) == CompensationSettings()


def test_payload_radius_shrinks_the_flange_box_and_is_checked(tmp_path: Path) -> None:
    """A mock-up of radius r about the flange stays inside the box when the flange stays inside the box shrunk by
    r on every side; a radius that leaves no room is refused with the key named."""
    from trajectories.preflight import check_pose

    from control.config import DEFAULT_ROBOT

    data = yaml.safe_load(Path(DEFAULT_ROBOT).read_text())
    base = load_robot_limits()
    data["workspace"]["payload_radius"] = 0.15
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data))
    shrunk = load_robot_limits(path)
    np.testing.assert_allclose(shrunk.workspace_min, base.workspace_min + 0.15)
    np.testing.assert_allclose(shrunk.workspace_max, base.workspace_max - 0.15)
    pose = np.array([base.workspace_max[0] - 0.10, -0.17, 0.64, 2.2, 2.2, 0.0])  # 10 cm inside the wall
    check_pose(pose, base)
    with pytest.raises(Exception, match="above the maximum"):
        check_pose(pose, shrunk)  # the mock-up's 15 cm would cross it
    data["workspace"]["payload_radius"] = 0.5  # the box is 0.85 m tall
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as err:
        load_robot_limits(path)
    assert err.value.key == "workspace.payload_radius" and "leaves no room" in str(err.value)
