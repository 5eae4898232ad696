"""The static-pose protocol (``ident sweep --static``) and mass, CoM and bias from it (``ident fit``).

Truth: the simulator's true payload and its sensor bias. The bias drifts (a random walk, the default scenario's
0.002 N/√s, 0.0002 N·m/√s), so what the poses determine is its mean over the session: the bias right after zeroing
(the sidecar's ``ground_truth_at_zero``) plus the mean drift, taken as half the drift at the end, with that
midpoint's own spread for a random walk, ``σ_rw·√(T/12)``, added to the fit's 1σ. Engines: the kinematic servo model and the
MuJoCo arm (finite joint stiffness, MuJoCo's own F/T sensor), the default scenario with ``engine: mujoco``.
"""

from __future__ import annotations

import functools
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from control.cli.demo import engine_scenario
from control.config import DEFAULT_SCENARIO, load_robot_limits
from control.yaml_io import load_yaml
from trajectories.limits import PreflightError
from trajectories.static_poses import gravity_in_tcp, plan_static_poses

ROOT = Path(__file__).resolve().parents[1]


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ident.cli", *args], cwd=ROOT, capture_output=True, text=True)


@functools.lru_cache(maxsize=None)
def static_log(engine: str, folder: str) -> Path:
    log = Path(folder) / f"static-{engine}.csv"
    where = [] if engine == "kinematic" else ["--scenario", str(engine_scenario(DEFAULT_SCENARIO, engine,
                                                                               Path(folder) / "mujoco.yaml"))]
    r = cli("sweep", "--static", "--quiet", "--out", str(log), *where)
    assert r.returncode == 0, r.stderr
    return log


def test_the_poses_spread_gravity_and_respect_the_limits() -> None:
    limits = load_robot_limits()
    qs = plan_static_poses(limits, 12)
    g = gravity_in_tcp(qs)
    assert len(qs) == 12 and np.allclose(np.linalg.norm(g, axis=1), 9.81)
    for q in qs:
        assert np.all(q >= limits.joint_position_min) and np.all(q <= limits.joint_position_max)
    tilt = np.degrees(np.arccos(np.clip(g[:, 2] / 9.81, -1, 1)))
    assert tilt.max() > 50.0 and tilt.min() < 15.0  # the cap is covered from its centre to its rim
    # The directions span 3-D (m, c and the bias separate only then): the smallest singular value of the centred
    # directions is not small.
    assert np.linalg.svd(g - g.mean(axis=0), compute_uv=False)[-1] > 3.0
    with pytest.raises(PreflightError):
        plan_static_poses(limits, 2)


@pytest.mark.parametrize("engine", ["kinematic", "mujoco"])
def test_static_fit_recovers_mass_com_and_bias_within_sigma(engine: str, tmp_path_factory) -> None:
    log = static_log(engine, str(tmp_path_factory.mktemp(f"static-{engine}")))
    meta = load_yaml(log.with_suffix(".meta.yaml"), "sidecar")
    truth = meta["ground_truth"]["payload"]
    zero, end = meta["ground_truth_at_zero"], meta["ground_truth_end"]
    drift = np.array(end["sensor_drift_tcp"]) - np.array(zero["sensor_drift_tcp"])
    bias_truth = np.array(zero["sensor_bias_tcp"]) + 0.5 * drift
    span = float(np.loadtxt(log, delimiter=",", skiprows=1, usecols=0)[[0, -1]] @ [-1.0, 1.0])
    rw = np.array(load_yaml(DEFAULT_SCENARIO, "scenario")["sensor"]["drift_std"])
    bias_truth_std = np.repeat(rw, 3) * np.sqrt(span / 12.0)
    r = cli("fit", str(log), "--json", "--dry-run", "--out", str(log.parent / "o.yaml"))
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert res["covariance"] == "static-wls" and res["inertia"] is None and res["static"]["poses"] == 12
    z_mass = (res["mass"] - truth["mass"]) / res["mass_std"]
    z_com = (np.array(res["com"]) - truth["com"]) / np.array(res["com_std"])
    st = res["static"]
    z_bias = (np.array(st["bias"]) - bias_truth) / np.hypot(st["bias_std"], bias_truth_std)
    assert abs(z_mass) < 3.0 and np.all(np.abs(z_com) < 3.0) and np.all(np.abs(z_bias) < 3.0), \
        (engine, z_mass, z_com.round(2), z_bias.round(2), st["birge_ratio"])
    # Accurate as well as honest: the payload wizard's kind of numbers.
    assert abs(res["mass"] - truth["mass"]) < 0.01 * truth["mass"]
    assert np.max(np.abs(np.array(res["com"]) - truth["com"])) < 0.002


def test_static_and_sweeps_fit_jointly(tmp_path: Path) -> None:
    log = static_log("kinematic", str(tmp_path))
    sweeps = tmp_path / "sweeps"
    r = cli("sweep", "--axis", "x", "--quiet", "--cycles", "3", "--out", str(sweeps / "x.csv"))
    assert r.returncode == 0, r.stderr
    r = cli("sweep", "--axis", "all", "--rotation", "--duration", "6", "--quiet", "--out-dir", str(sweeps))
    assert r.returncode == 0, r.stderr
    logs = sorted(str(p) for p in sweeps.glob("*.csv"))
    alone = json.loads(cli("fit", *logs, "--json", "--dry-run", "--out", str(tmp_path / "o.yaml")).stdout)
    joint = cli("fit", *logs, str(log), "--json", "--dry-run", "--out", str(tmp_path / "o.yaml"))
    assert joint.returncode == 0, joint.stderr
    res = json.loads(joint.stdout)
    truth = load_yaml(log.with_suffix(".meta.yaml"), "sidecar")["ground_truth"]["payload"]
    # Independent data: the joint 1σ is below both and the inertia still comes from the sweeps.
    assert res["mass_std"] < min(alone["mass_std"], res["static"]["mass_std"]) * 1.001
    assert res["inertia"] is not None and abs(res["mass"] - truth["mass"]) < 3 * res["mass_std"]
    assert np.all(np.abs(np.array(res["com"]) - truth["com"]) < 3 * np.array(res["com_std"]))
    assert "static poses fused" in joint.stderr


def test_bad_static_flags_are_one_line(tmp_path: Path) -> None:
    for args, words in ((["--static", "--axis", "x"], "drop --axis"), (["--poses", "5", "--axis", "x"], "--static"),
                        (["--static", "--poses", "2"], "at least 3")):
        r = cli("sweep", *args, "--out", str(tmp_path / "s.csv"))
        assert r.returncode == 2 and words in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert not (tmp_path / "s.csv").exists()
