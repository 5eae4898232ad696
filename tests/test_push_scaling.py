"""The benchmarks' shortened hand push: its impulse, its share under the deadband, what it keeps.

Checked against the simulator's own push wrench integrated in time (``OperatorPushes``) and against the raised
cosine's closed form: the share of ``(1 − cos 2πu)/2`` carried below ``c`` of its peak is
``2u_c − sin(2πu_c)/π`` with ``cos 2πu_c = 1 − 2c``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from control.config import load_scenario
from control.robot.sim.pushes import OperatorPushes

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from hardware_world import scaled_push_copy  # noqa: E402


@pytest.mark.parametrize("min_peak", [0.0, 10.0])
def test_shortened_push_carries_m_v_and_keeps_point_profile_direction(tmp_path: Path, min_peak: float) -> None:
    name = "paper_hardware_push_y"
    shipped = load_scenario(Path(__file__).resolve().parents[1] / "configs" / "scenarios" / f"{name}.yaml")
    path, how = scaled_push_copy(name, tmp_path, 0.1, 2.5, min_peak)
    scaled = load_scenario(path)
    (a,), (b,) = shipped.pushes, scaled.pushes
    dt = 1e-4
    t = np.arange(b.start_s, b.start_s + b.duration_s, dt) + dt / 2
    pushes = OperatorPushes(scaled.pushes, scaled.payload.com)
    impulse = sum(pushes.wrench(float(ti), np.eye(3))[:3] for ti in t) * dt
    assert np.linalg.norm(impulse) == pytest.approx(scaled.payload.mass * 0.1, rel=1e-3)
    peak = max(np.linalg.norm(a.force), min_peak)
    np.testing.assert_allclose(b.force, a.force / np.linalg.norm(a.force) * peak, rtol=1e-12)
    np.testing.assert_allclose(b.point, a.point)
    assert (b.profile, b.start_s) == (a.profile, a.start_s)
    c = 2.5 / peak
    u_c = math.acos(1.0 - 2.0 * c) / (2.0 * math.pi)
    assert how[0]["under_deadband_pct"] == pytest.approx(100 * (2 * u_c - math.sin(2 * math.pi * u_c) / math.pi),
                                                         abs=0.01)
