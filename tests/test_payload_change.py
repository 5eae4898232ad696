"""The scenario event ``payload_change``: a body attached to the mock-up during the run, on both engines.

After the change the held arm's sensor must read the static wrench of the combined body, worked out here in closed
form from the two bodies separately (no combined inertial parameters): ``F = (m₁ + m₂) g``,
``τ = (R c₁) × m₁ g + (R c₂) × m₂ g`` (world axes, about the TCP), with ``R`` the flange rotation read back.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from control.cli import main as control_main
from control.config import CONFIG_DIR, ConfigError, PayloadChange, SensorModel, load_scenario
from control.payload import InertialParams
from control.robot.sim.engine import SimulatedUR10e
from trajectories.frames import GRAVITY

BASE = load_scenario()
QUIET = SensorModel(force_noise_std=0.0, torque_noise_std=0.0, bias=np.zeros(6), drift_std=(0.0, 0.0),
                    spike_rate_hz=0.0)
PART = InertialParams(2.0, [0.06, 0.09, -0.07], [[0.004, 0.0005, 0.0], [0.0005, 0.003, 0.0], [0.0, 0.0, 0.005]])
GRASP = CONFIG_DIR / "scenarios" / "grasp_x.yaml"


def _static_wrench(rot: np.ndarray, bodies: list[InertialParams]) -> np.ndarray:
    g = np.asarray(GRAVITY)
    force = sum(b.mass * g for b in bodies)
    torque = sum(np.cross(rot @ b.com, b.mass * g) for b in bodies)
    return np.concatenate([force, torque])


def _hold(sim: SimulatedUR10e, until_s: float) -> None:
    while sim.time < until_s - 1e-9:
        sim.tick(publish=False)


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
def test_the_sensor_reads_the_combined_body_after_the_change(engine: str) -> None:
    sc = dataclasses.replace(BASE, engine=engine, sensor=QUIET, payload_changes=(PayloadChange(0.5, PART),))
    sim = SimulatedUR10e(sc)
    _hold(sim, 0.4)
    before = _static_wrench(pin.exp3(sim.tcp_pose()[3:]), [BASE.payload])
    assert np.allclose(sim.ft_raw_wrench(), before, atol=1e-3)
    # The held MuJoCo arm sags under the extra 2 kg and rings out on its servo; 2.5 s later it is at rest.
    _hold(sim, 3.0)
    after = _static_wrench(pin.exp3(sim.tcp_pose()[3:]), [BASE.payload, PART])
    reading = sim.ft_raw_wrench()
    assert np.allclose(reading[:3], after[:3], atol=2e-3)  # N, of 90 N
    assert np.allclose(reading[3:], after[3:], atol=2e-4)  # N·m
    assert np.linalg.norm(after[:3] - before[:3]) == pytest.approx(2.0 * 9.81, rel=1e-9)  # the part's weight shows
    truth = sim.ground_truth()
    assert truth["payload"]["mass"] == pytest.approx(BASE.payload.mass + 2.0)
    assert truth["initial_payload"]["mass"] == BASE.payload.mass and truth["payload_changes"][0]["at_s"] == 0.5


def test_a_push_without_a_point_goes_through_the_new_com() -> None:
    """After the change a push "at the CoM" is at the combined body's CoM: no torque about it."""
    sc = dataclasses.replace(BASE, sensor=QUIET, payload_changes=(PayloadChange(0.1, PART),),
                             pushes=(dataclasses.replace(_a_push(), start_s=0.2),))
    sim = SimulatedUR10e(sc)
    _hold(sim, 0.3)
    ext = sim.true_external_wrench()
    rot = pin.exp3(sim.tcp_pose()[3:])
    com = (BASE.payload.mass * BASE.payload.com + PART.mass * PART.com) / (BASE.payload.mass + PART.mass)
    assert np.allclose(ext[3:], np.cross(rot @ com, ext[:3]), atol=1e-12)


def _a_push():  # type: ignore[no-untyped-def]
    from control.config import Push

    return Push(start_s=0.0, duration_s=0.5, force=np.array([-5.0, 0.0, 0.0]), profile="constant")


def test_the_shipped_grasp_scenario_loads() -> None:
    sc = load_scenario(GRASP)
    (change,) = sc.payload_changes
    assert change.body.mass == pytest.approx(2.0)
    assert np.linalg.norm(change.body.com - sc.payload.com) > 0.05  # off-centre
    pushes = sorted(p.start_s for p in sc.pushes)
    assert len(pushes) == 2 and pushes[0] < change.at_s < pushes[1]
    assert sc.payload_at(change.at_s).mass == pytest.approx(sc.payload.mass + 2.0)


@pytest.mark.parametrize(("block", "where"), [
    ("payload_change: {at_s: 5.0, mass: 6.0, com: [0, 0, 0.05], inertia: [0.01, 0.01, 0.01]}", "payload_change"),
    ("payload_change: {at_s: -1.0, mass: 1.0, com: [0, 0, 0.05], inertia: [0.01, 0.01, 0.01]}", "payload_change.at_s"),
    ("payload_change: {at_s: 5.0, mass: 1.0, com: [0, 0, 50], inertia: [0.01, 0.01, 0.01]}", "payload_change.com"),
    ("payload_change: [{at_s: 5.0, mass: 1.0, com: [0, 0, 0.05], inertia: [0.01, 0.01, 0.5]}]",
     "payload_change[0].inertia"),
    ("payload_change: {at_s: 5.0, mass: 1.0, com: [0, 0, 0.05], inertia: [0.01, 0.01, 0.01], when: 3}",
     "payload_change.when"),
    ("payload_change: 3", "payload_change"),
])
def test_a_bad_payload_change_is_one_line_exit_2_nothing_written(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                                 block: str, where: str) -> None:
    good = GRASP.read_text(encoding="utf-8")
    text = "\n".join(ln for ln in _without_key(good, "payload_change")) + "\n" + block + "\n"
    p = tmp_path / "bad.yaml"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as exc:
        load_scenario(p)
    assert exc.value.key == where
    log = tmp_path / "run.csv"
    code = control_main(["run", "--scenario", str(p), "--log", str(log), "--duration", "1"])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert code == 2 and len(err) == 1 and where in err[0] and "Traceback" not in err[0]
    assert not log.exists() and not (tmp_path / "run.meta.yaml").exists()


def _without_key(text: str, key: str) -> list[str]:
    """The YAML lines without the top-level ``key`` block (its line and the indented ones after it)."""
    out, skipping = [], False
    for ln in text.splitlines():
        if ln.startswith(key + ":"):
            skipping = True
            continue
        if skipping and (ln.startswith(" ") or ln.startswith("-") or not ln.strip()):
            continue
        skipping = False
        out.append(ln)
    return out
