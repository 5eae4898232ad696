"""The simulator's readings of one ``state()`` call describe one instant, at any control rate.

A real UR samples its encoders and the F/T sensor together; ``ident fit`` pairs each logged wrench with the motion
of the same row. Here the logs of ``ident sweep`` (noise-free sensor) are checked against the rigid-body physics of
the logged poses alone: the flange acceleration is the central second difference of the logged positions, the
velocity their central first difference, and the reading must equal ``m·(g − a)`` (minus the weight zeroed at
rest) to a tolerance far below the ~30 mN that a half-tick (1 ms) offset would leave, and the ~1 N of the old
125 Hz sawtooth sampled at a fixed phase. Then ``ident fit`` from the actual motion at 125 Hz with the paper's
noise must recover the true mass.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from control.config import load_scenario
from control.logs import read_log
from ident.cli import main
from trajectories.frames import rotvec_to_matrix

TRUTH = load_scenario().payload  # configs/scenarios/default.yaml: 7.2 kg, CoM off every axis


def _quiet_scenario(tmp_path: Path) -> Path:
    """The default mock-up on a perfect sensor: no noise, bias, drift or spikes."""
    path = tmp_path / "quiet.yaml"
    path.write_text(yaml.safe_dump({
        "name": "quiet", "seed": 0,
        "payload": {"mass": float(TRUTH.mass), "com": TRUTH.com.tolist(), "inertia": TRUTH.inertia.tolist()},
        "sensor": {"force_noise_std": 0.0, "torque_noise_std": 0.0, "bias": [0.0] * 6, "drift_std": [0.0, 0.0],
                   "spike_rate_hz": 0.0},
    }), encoding="utf-8")
    return path


@pytest.mark.parametrize("rate", [125, 500])
def test_logged_wrench_is_m_times_g_minus_the_logged_acceleration(tmp_path: Path, rate: int) -> None:
    out = tmp_path / f"x{rate}.csv"
    assert main(["sweep", "--axis", "x", "--amplitude", "100", "--frequency", "0.5", "--cycles", "3",
                 "--rate", str(rate), "--settle", "0.2", "--scenario", str(_quiet_scenario(tmp_path)),
                 "--out", str(out), "--quiet"]) == 0
    log = read_log(out)
    t = log.time
    dt = 1.0 / rate
    np.testing.assert_allclose(np.diff(t), dt, atol=1e-9)  # one row per control period, none stale or skipped
    pose = log.vector("actual_TCP_pose")
    p = pose[:, :3]
    acc = (p[2:] - 2.0 * p[1:-1] + p[:-2]) / dt**2  # at rows 1 … n−2, from the positions alone
    vel = (p[2:] - p[:-2]) / (2.0 * dt)
    assert np.abs(acc[:, 0]).max() > 1.0  # a real sweep: > 7 N of inertial force
    rotations = [rotvec_to_matrix(r) for r in pose[:, 3:]]
    assert max(np.linalg.norm(r - rotations[0]) for r in rotations) < 1e-4  # (nearly) a pure translation

    # Zeroed at rest on the start pose with no payload configured: the reading is m(g − a) − m·g = −m·a, and the
    # torque about the TCP is the CoM's lever arm on it, c_w × (−m·a) (rotation terms are below 1e-6 here).
    m = float(TRUTH.mass)
    c_w = rotations[0] @ TRUTH.com
    expected_f = -m * acc
    expected_tau = np.cross(c_w, expected_f)
    for column in ("actual_TCP_force", "ft_raw_wrench"):
        w = log.vector(column)[1:-1]
        err_f = np.abs(w[:, :3] - expected_f).max()
        err_tau = np.abs(w[:, 3:] - expected_tau).max()
        assert err_f < 3e-3, (column, err_f)  # N; a 1 ms offset leaves ~30 mN, the old 125 Hz sawtooth ~1 N
        assert err_tau < 5e-4, (column, err_tau)  # N·m
    # The logged speed is the velocity of the same instant as the pose.
    speed = log.vector("actual_TCP_speed")[1:-1]
    assert np.abs(speed[:, :3] - vel).max() < 1e-4  # m/s; a central difference's own error is ~4e-5 at 125 Hz
    assert np.abs(speed[:, 3:]).max() < 1e-4


def test_mass_from_actual_motion_at_125_hz(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Paper noise (default scenario: 0.3 N, bias, drift), short sweeps along X and Y at the paper's 125 Hz."""
    logs = []
    for axis in ("x", "y"):
        out = tmp_path / f"{axis}.csv"
        assert main(["sweep", "--axis", axis, "--amplitude", "80", "--frequency", "0.8", "--cycles", "4",
                     "--rate", "125", "--settle", "0.2", "--out", str(out), "--quiet"]) == 0
        logs.append(str(out))
    capsys.readouterr()
    assert main(["fit", *logs, "--method", "wls", "--json", "--dry-run"]) == 0
    data = json.loads(capsys.readouterr().out.splitlines()[0])
    # The 1σ is the HAC one (it allows for the drift's correlation), a little wider than the white-noise
    # σ this bound was first set for (0.0076 against < 0.007 kg); the motion is consistent with the wrench when the
    # mass is within 0.3 % and within 3σ of the truth.
    assert data["mass_std"] < 0.008
    assert data["mass"] == pytest.approx(TRUTH.mass, rel=0.003)
    assert abs(data["mass"] - TRUTH.mass) <= 3 * data["mass_std"]
