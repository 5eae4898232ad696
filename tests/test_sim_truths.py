"""The simulator's truths against the controller's assumptions: a wrench–motion skew and a servo whose
delay and bandwidth differ from its model, on both engines, checked against closed forms.

* Skew: on a steady sinusoid ``x = A sin ωt`` the noise-free reading is ``F_x = −m ẍ = m ω² x`` (the rigid mock-up's
  inertial reaction, gravity along z), so the phase of ``F_x`` against the logged ``x`` is 0 without skew and
  ``−ω s`` with it: the reading is the delayed sinusoid.
* Servo truth: the same command streamed with and without the truth; the ratio of the two steady responses at each
  frequency is the truth alone, ``e^{−jωd}/(1 + jω/ω_b)`` (the modelled servo and the MuJoCo arm's own dynamics,
  after it, cancel): its phase ``−ωd − atan(ω/ω_b)`` and gain ``1/√(1 + (ω/ω_b)²)``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml

from control.config import ConfigError, Scenario, SensorModel, ServoTruth, load_scenario
from control.robot.sim.engine import SimulatedUR10e

BASE = load_scenario()
QUIET = SensorModel(force_noise_std=0.0, torque_noise_std=0.0, bias=np.zeros(6), drift_std=(0.0, 0.0),
                    spike_rate_hz=0.0)
SETTLE_S = 1.0  # after the 0.5 s ramp-in: the servo's transient (3 × lookahead) has died out


def _scenario(engine: str, skew: float = 0.0, truth: ServoTruth = ServoTruth()) -> Scenario:
    return dataclasses.replace(BASE, engine=engine, sensor=dataclasses.replace(QUIET, wrench_skew_s=skew),
                               servo=truth)


def _stream(scenario: Scenario, lines: list[tuple[float, float]], seconds: float) -> tuple[np.ndarray, ...]:
    """servoL every 2 ms tick of ``x0 + Σ A sin(2π f t)`` along world x (ramped in over 0.5 s); returns the times,
    the command, the actual x and the raw force x after the settling time."""
    sim = SimulatedUR10e(scenario)
    start = sim.tcp_pose()
    rows = []
    for k in range(int(round(seconds / sim.tick_s))):
        t = k * sim.tick_s
        s = min(1.0, t / 0.5) * sum(a * math.sin(2.0 * math.pi * f * t) for a, f in lines)
        target = start.copy()
        target[0] += s
        snap = sim.snapshot
        rows.append((snap.time, s, snap.tcp_pose[0] - start[0], snap.ft_raw_wrench[0]))
        assert sim.servo_l(target, sim.tick_s, 0.05, 500.0), sim.stop_reason
        sim.tick(publish=False)
    data = np.array(rows)
    keep = data[:, 0] >= SETTLE_S
    return tuple(data[keep].T)


def _phasor(t: np.ndarray, y: np.ndarray, f: float) -> complex:
    """Least-squares ``a sin ωt + b cos ωt + c`` at ``f``: the complex amplitude ``a + j b`` (y = Im(P e^{jωt}))."""
    w = 2.0 * math.pi * f
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    a, b, _ = np.linalg.lstsq(basis, y, rcond=None)[0]
    return complex(a, b)


def _lag(t: np.ndarray, y: np.ndarray, reference: np.ndarray, f: float) -> float:
    """How late ``y`` is against ``reference`` at ``f`` (s): minus their phase difference over ω."""
    py, pr = _phasor(t, y, f), _phasor(t, reference, f)
    return -math.remainder(math.atan2(py.imag, py.real) - math.atan2(pr.imag, pr.real), 2 * math.pi) / (2 * math.pi * f)


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
@pytest.mark.parametrize("skew", [0.008, 0.005])
def test_the_reading_is_the_delayed_inertial_reaction(engine: str, skew: float) -> None:
    f = 3.0
    w = 2.0 * math.pi * f
    t, _, x, fx = _stream(_scenario(engine, skew), [(0.002, f)], 3.0)
    t0, _, x0, fx0 = _stream(_scenario(engine, 0.0), [(0.002, f)], 3.0)
    np.testing.assert_array_equal(x, x0)  # the skew changes the reading, never the motion
    # The same motion's reading, s later: the delayed sinusoid (a phase −ω s, the same gain).
    assert abs(_lag(t, fx, fx0, f) - skew) < 2e-5, (engine, skew, _lag(t, fx, fx0, f))
    # (the gain to 0.5 %: the MuJoCo arm's amplitude is still settling by 0.1–0.2 % over the window, s apart)
    assert abs(abs(_phasor(t, fx, f)) / abs(_phasor(t0, fx0, f)) - 1.0) < 5e-3
    if engine == "kinematic":
        # The rigid mock-up on a pure translation: F_x = m ω² x exactly, in phase without the skew.
        assert abs(_lag(t0, fx0, x0, f)) < 2e-5
        assert abs(abs(_phasor(t0, fx0, f)) / abs(_phasor(t0, x0, f)) / (BASE.payload.mass * w * w) - 1.0) < 0.01
        assert abs(_lag(t, fx, x, f) - skew) < 2e-5


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
def test_the_servo_truth_is_a_delay_and_a_first_order_lag(engine: str) -> None:
    delay, bandwidth = 0.012, 4.0
    lines = [(0.002, 1.0), (0.0008, 3.0), (0.0003, 7.0)]
    t, c, x, _ = _stream(_scenario(engine), lines, 4.0)
    t1, c1, x1, _ = _stream(_scenario(engine, truth=ServoTruth(delay, bandwidth)), lines, 4.0)
    np.testing.assert_array_equal(c, c1)  # the same command
    for _, f in lines:
        w = 2.0 * math.pi * f
        ratio = _phasor(t1, x1, f) / _phasor(t, x, f)
        truth = complex(math.cos(-w * delay), math.sin(-w * delay)) / complex(1.0, w / (2.0 * math.pi * bandwidth))
        assert abs(abs(ratio) / abs(truth) - 1.0) < 0.01, (engine, f, abs(ratio), abs(truth))
        phase_error = math.remainder(math.atan2(ratio.imag, ratio.real) - math.atan2(truth.imag, truth.real),
                                     2 * math.pi)
        assert abs(phase_error) < math.radians(0.5), (engine, f, math.degrees(phase_error))


def test_without_the_keys_the_run_is_bit_for_bit_the_old_one() -> None:
    lines = [(0.002, 2.0)]
    plain = _stream(_scenario("kinematic"), lines, 1.5)
    explicit = _stream(_scenario("kinematic", 0.0, ServoTruth(0.0, None)), lines, 1.5)
    for a, b in zip(plain, explicit):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("block, where", [
    ({"sensor": {"wrench_skew_s": -0.004}}, "sensor.wrench_skew_s"),
    ({"sensor": {"wrench_skew_s": 0.5}}, "sensor.wrench_skew_s"),
    ({"servo": {"extra_delay_s": -0.01}}, "servo.extra_delay_s"),
    ({"servo": {"bandwidth_hz": 0.0}}, "servo.bandwidth_hz"),
    ({"servo": {"bandwidth_hz": "fast"}}, "servo.bandwidth_hz"),
    ({"servo": {"extra_delay": 0.01}}, "servo.extra_delay"),
])
def test_a_bad_truth_key_is_one_line_naming_it(tmp_path, block: dict, where: str) -> None:
    truth = BASE.payload
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"payload": {"mass": truth.mass, "com": truth.com.tolist(),
                                                "inertia": truth.inertia.tolist()}, **block}), encoding="utf-8")
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert f": {where}:" in str(err.value) and "\n" not in str(err.value)


def test_control_run_refuses_a_bad_truth_with_exit_2_and_writes_nothing(tmp_path, capsys) -> None:
    from control.cli import main

    path = tmp_path / "bad.yaml"
    truth = BASE.payload
    path.write_text(yaml.safe_dump({"payload": {"mass": truth.mass, "com": truth.com.tolist(),
                                                "inertia": truth.inertia.tolist()},
                                    "servo": {"bandwidth_hz": -3}}), encoding="utf-8")
    log = tmp_path / "run.csv"
    assert main(["run", "--scenario", str(path), "--log", str(log), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "servo.bandwidth_hz" in err and "\n" not in err
    assert not log.exists()
