"""The sensor correction: its model against the simulator's own sensor artefacts, its joint fit with
the payload (injected errors of known size recovered, a clean sensor's terms within their σ of zero), the config
round trip, and the controller applying it only when asked."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from control.config import SensorArtefactParams, load_mockup
from control.law.body import quat_to_matrix
from control.law.controller import AdmittanceController, replay_controller
from control.payload import InertialParams
from control.robot.sim.sensor_artefacts import SensorArtefacts
from control.sensor_correction import N_JOINTS, SensorCorrection, SensorCorrector, gravity_direction_tcp
from ident.fit import FitOptions, run_fit
from ident.synthetic import HOME_ROTATION, joint_velocities, paper_protocol, sweep_columns, write_columns_csv
from trajectories.frames import matrix_to_rotvec, rotvec_to_matrix

ROOT = Path(__file__).resolve().parents[1]
TRUTH = InertialParams(7.2, [0.118, -0.016, -0.012], [[0.38, 0.012, -0.008], [0.012, 0.51, 0.015], [-0.008, 0.015, 0.295]])
EPS = 0.01  # rad/s, the simulator's smoothing of sign(q̇) in the injected errors
RATE = 125.0


def injected_artefacts() -> SensorArtefactParams:
    """The paper_hardware preset's crosstalk (1.6 N on Fx/Fy/Fz from joints 1/2/3, 0.075 N·m on τz from joint 6),
    a viscous term and two gravity offsets, one of them of the payload's own shape."""
    c = np.zeros((6, 6))
    c[0, 0] = c[1, 1] = c[2, 2] = 1.6
    c[5, 5] = 0.075
    v = np.zeros((6, 6))
    v[1, 3] = 2.0  # N·s/rad: Fy from joint 4
    g = np.zeros((6, 3))
    g[0, 1] = 0.6  # N: Fx from ĝ_y
    g[1, 1] = 0.5  # N: Fy from ĝ_y, which the payload's gravity m·|g|·ĝ_T also has: taken for mass if not modelled
    return SensorArtefactParams(crosstalk_coulomb=c, crosstalk_viscous=v, crosstalk_velocity_tolerance=EPS,
                                gravity_offset=g)


def simulator_error(art: SensorArtefactParams, qd: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """The simulator's error term in {T} (control/robot/sim/sensor_artefacts.py), per sample."""
    model = SensorArtefacts(art, 1.0 / RATE, np.random.default_rng(0))
    return np.array([model.error(q, r.T @ np.array([0.0, 0.0, -1.0]), dynamic=False) for q, r in zip(qd, rot)])


@pytest.fixture(scope="module")
def sweeps() -> list[dict[str, np.ndarray]]:
    """The paper's protocol at 125 Hz (synthetic, white noise), with each sweep's joint speeds from the UR10e's IK."""
    rng = np.random.default_rng(7)
    out = []
    for spec in paper_protocol():
        cols = sweep_columns(spec, TRUTH, RATE, bias_tcp=np.array([1.2, -0.8, 2.0, 0.05, -0.04, 0.03]), rng=rng)
        cols["actual_qd"] = joint_velocities(cols)
        out.append(cols)
    return out


def write_logs(tmp: Path, sweeps: list[dict[str, np.ndarray]], art: SensorArtefactParams | None) -> list[Path]:
    paths = []
    for i, cols in enumerate(sweeps):
        cols = dict(cols)
        if art is not None:
            rot = np.array([rotvec_to_matrix(r) for r in cols["actual_TCP_pose"][:, 3:]])
            e = simulator_error(art, cols["actual_qd"], rot)
            cols["ft_raw_wrench"] = cols["ft_raw_wrench"] + np.hstack([np.einsum("nij,nj->ni", rot, e[:, :3]),
                                                                       np.einsum("nij,nj->ni", rot, e[:, 3:])])
        paths.append(write_columns_csv(tmp / f"sweep{i}.csv", cols, ["timestamp", "actual_TCP_pose", "actual_TCP_speed",
                                                                      "ft_raw_wrench", "actual_qd"]))
    return paths


def test_the_corrector_removes_the_simulators_own_error_terms() -> None:
    """Against independent code: the simulator's artefact model (what a reading carries) and the controller's
    per-step correction with the same coefficients give the same world wrench, relative to rest at R₀."""
    art = injected_artefacts()
    k = np.hstack([art.crosstalk_coulomb, art.crosstalk_viscous, art.gravity_offset])
    sc = SensorCorrection(k, EPS)
    rng = np.random.default_rng(3)
    r0 = HOME_ROTATION
    corrector = SensorCorrector(sc, tuple(r0.reshape(9)))
    rest = simulator_error(art, np.zeros((1, 6)), r0[None])[0]
    for _ in range(20):
        qd = rng.normal(scale=0.05, size=6)
        r = rotvec_to_matrix(rng.normal(scale=0.3, size=3)) @ r0
        e = simulator_error(art, qd[None], r[None])[0]
        expected = np.concatenate([r @ e[:3] - r0 @ rest[:3], r @ e[3:] - r0 @ rest[3:]])
        got = np.array(corrector.world(tuple(qd), tuple(r.reshape(9))))
        assert np.allclose(got, expected, atol=1e-12)
        assert np.allclose(sc.error_world(qd[None], r[None])[0] - np.concatenate([r0 @ rest[:3], r0 @ rest[3:]]),
                           expected, atol=1e-12)


def test_the_joint_fit_recovers_injected_errors_and_keeps_the_payload(tmp_path: Path, sweeps) -> None:
    art = injected_artefacts()
    logs = write_logs(tmp_path, sweeps, art)
    plain = run_fit(FitOptions(logs=logs, method="wls"))
    fit = run_fit(FitOptions(logs=logs, method="wls", sensor_correction=True))
    fc = fit.sensor_correction
    assert fc is not None and fc.model.std is not None
    k_true = np.hstack([art.crosstalk_coulomb, art.crosstalk_viscous, art.gravity_offset])
    k, sd = fc.model.coefficients, fc.model.std
    for j, i in ((0, 0), (1, 1), (2, 2), (5, 5), (1, N_JOINTS + 3), (0, 13)):
        assert fc.determined[j, i], (j, i)
        assert abs(k[j, i] - k_true[j, i]) < 4.0 * sd[j, i], (j, i, k[j, i], sd[j, i])
        assert abs(k[j, i] - k_true[j, i]) < 0.05 * abs(k_true[j, i]), (j, i, k[j, i])
    # ĝ_z hardly changes in 12° rotations about a tool pointing down: its offset cannot be told from the bias.
    assert not fc.determined[0, 14] and not math.isfinite(sd[0, 14])
    # The offset of the payload's own shape is told from the mass by the accelerations only: found within its
    # (larger) σ, and the mass below within its σ (without the term in the model it would be 51 g heavy).
    assert fc.determined[1, 13] and abs(k[1, 13] - 0.5) < 3.0 * sd[1, 13] and sd[1, 13] < 0.5
    # Everything else that is determined is zero within its σ (no term invents what was not injected).
    z = (k - k_true) / sd
    ok = np.isfinite(z)
    assert ok.sum() > 60 and np.max(np.abs(z[ok])) < 4.5 and np.mean(np.abs(z[ok]) < 2.0) > 0.85
    # The payload is the truth's within its σ; the residual diagnostics that flag the uncorrected fit's misfit
    # (structure the sensor model lacks) are quiet once the correction is in the model.
    assert abs(fit.params.mass - TRUTH.mass) < 3.0 * fit.uncertainty.mass_std
    assert np.all(np.abs(fit.params.com - TRUTH.com) < 3.0 * fit.uncertainty.com_std)
    assert sum("structure the sensor model lacks" in w for w in plain.warnings) >= 3
    assert not any("structure the sensor model lacks" in w for w in fit.warnings), fit.warnings
    # The residual is the sensor's white noise again (0.3 N, 0.02 N·m), which it was not without the correction.
    assert np.all(np.array(fit.correction_rms["with"]) < 1.05 * np.array([0.3] * 3 + [0.02] * 3))
    assert max(fit.correction_rms["without"][:3]) > 1.0


def test_a_clean_sensors_correction_terms_are_zero_within_their_sigma(tmp_path: Path, sweeps) -> None:
    logs = write_logs(tmp_path, sweeps, None)
    plain = run_fit(FitOptions(logs=logs, method="wls"))
    fit = run_fit(FitOptions(logs=logs, method="wls", sensor_correction=True))
    fc = fit.sensor_correction
    assert fc is not None and fc.model.std is not None
    z = fc.model.coefficients / fc.model.std
    ok = np.isfinite(z)
    assert ok.sum() > 60
    assert np.mean(np.abs(z[ok]) < 2.0) > 0.85 and np.max(np.abs(z[ok])) < 4.5
    assert np.sum(z[ok] ** 2) / ok.sum() < 1.5  # the σ are not too small as a set
    assert fc.significant_terms() == [] or len(fc.significant_terms()) <= 1
    # Fitting the (empty) correction moves the mass by no more than nested estimators differ, σ_Δ² = σ_c² − σ_p².
    sd_diff = math.sqrt(max(fit.uncertainty.mass_std**2 - plain.uncertainty.mass_std**2, 0.0))
    assert abs(fit.params.mass - plain.params.mass) < 3.0 * sd_diff
    assert abs(fit.params.mass - TRUTH.mass) < 3.0 * fit.uncertainty.mass_std


def test_ident_fit_writes_the_correction_and_control_loads_it(tmp_path: Path, sweeps) -> None:
    logs = write_logs(tmp_path, sweeps, injected_artefacts())
    out = tmp_path / "fitted.yaml"
    done = subprocess.run([sys.executable, "-m", "ident.cli", "fit", *map(str, logs), "--sensor-correction",
                           "--out", str(out)], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "sensor correction" in done.stdout and "Fx ← sign(qd1)" in done.stdout
    cfg = load_mockup(out)
    sc = cfg.controller.sensor_correction
    assert sc is not None and sc.apply and sc.provenance is not None
    assert abs(sc.coulomb[0, 0] - 1.6) < 0.08
    raw = yaml.safe_load(out.read_text())["controller"]["sensor_correction"]
    assert raw["apply"] is True and len(raw["coulomb"]) == 6


def test_a_log_without_joint_speeds_is_refused_in_one_line(tmp_path: Path, sweeps) -> None:
    cols = sweeps[0]
    log = write_columns_csv(tmp_path / "noqd.csv", cols, ["timestamp", "actual_TCP_pose", "actual_TCP_speed",
                                                          "ft_raw_wrench"])
    out = tmp_path / "never.yaml"
    done = subprocess.run([sys.executable, "-m", "ident.cli", "fit", str(log), "--sensor-correction", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and "actual_qd" in done.stderr
    assert not out.exists()


def _controller_inputs(n: int = 300) -> tuple[list[list[float]], list[list[float]], list[list[float]]]:
    rng = np.random.default_rng(11)
    wrench = (rng.normal(scale=0.3, size=(n, 6)) + np.array([3.0, 0.0, 0.0, 0.0, 0.0, 0.0])).tolist()
    q = np.tile([0.0, -1.57, 1.57, -1.57, -1.57, 0.0], (n, 1)).tolist()
    qd = (0.05 * np.sin(np.linspace(0.0, 6.0, n))[:, None] * np.ones((n, 6))).tolist()
    return wrench, q, qd


def test_the_controller_applies_the_correction_only_when_asked() -> None:
    cfg = load_mockup()
    params = cfg.controller
    pose0 = [-0.49, -0.17, 0.64, *matrix_to_rotvec(HOME_ROTATION)]
    k = np.zeros((6, 15))
    k[0, 0] = 1.6
    off = SensorCorrection(k, EPS, apply=False)
    on = SensorCorrection(k, EPS, apply=True)
    wrench, q, qd = _controller_inputs()
    bias = [0.0] * 6
    base = replay_controller(cfg.payload, params, pose0, bias, wrench, q, qd)
    with_off = replay_controller(cfg.payload, replace(params, sensor_correction=off),
                                 pose0, bias, wrench, q, qd)
    assert [r.pose for r in base] == [r.pose for r in with_off]  # bit for bit
    assert [r.unbiased for r in base] == [r.unbiased for r in with_off]
    ctrl = AdmittanceController(cfg.payload, replace(params, sensor_correction=on), pose0)
    r = ctrl.step(wrench[10], q[10], qd[10])
    rot = np.array(quat_to_matrix(ctrl.model.quaternion)).reshape(3, 3)
    expected_fx = wrench[10][0] - (rot @ np.array([1.6 * math.tanh(qd[10][0] / EPS), 0.0, 0.0]))[0]
    assert abs(r.unbiased[0] - expected_fx) < 1e-12
    assert gravity_direction_tcp(HOME_ROTATION[None])[0] == pytest.approx([0.0, 0.0, 1.0])
