"""The scenario's pushes (control/robot/sim/pushes.py) against their closed forms.

Impulse of a push of peak force F over T: half sine ``∫ sin(πt/T) dt = 2T/π``, raised cosine
``∫ (1 − cos(2πt/T))/2 dt = T/2``, constant ``T``; summed here as the simulator applies the wrench, once per 2 ms
tick. About the CoM ``c`` the torque of a force F at the point ``p`` (both in {T}) is ``R(p − c) × F`` (world).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from control.config import Push
from control.robot.sim.pushes import OperatorPushes
from trajectories.frames import rotvec_to_matrix

COM = np.array([0.1228, -0.0145, -0.0142])
TICK_S = 0.002


def _impulse(pushes: OperatorPushes, rot: np.ndarray, until_s: float) -> np.ndarray:
    return sum((pushes.wrench(k * TICK_S, rot) for k in range(int(until_s / TICK_S) + 1)), np.zeros(6)) * TICK_S


@pytest.mark.parametrize("profile, fraction", [("half_sine", 2.0 / math.pi), ("raised_cosine", 0.5), ("constant", 1.0)])
def test_impulse_is_the_closed_form(profile: str, fraction: float) -> None:
    force = np.array([3.0, -8.0, 10.0])
    push = Push(start_s=0.5, duration_s=1.5, force=force, point=np.array([0.3, 0.1, -0.2]), profile=profile)
    impulse = _impulse(OperatorPushes([push], COM), np.eye(3), 3.0)[:3]
    np.testing.assert_allclose(impulse, fraction * 1.5 * force, rtol=1e-3)


def test_several_pushes_add_up() -> None:
    a = Push(start_s=0.2, duration_s=0.8, force=np.array([0.0, 0.0, 6.0]), profile="raised_cosine")
    b = Push(start_s=0.6, duration_s=0.6, force=np.array([4.0, 0.0, 0.0]), profile="half_sine")
    impulse = _impulse(OperatorPushes([a, b], COM), np.eye(3), 2.0)[:3]
    np.testing.assert_allclose(impulse, [4.0 * 0.6 * 2.0 / math.pi, 0.0, 6.0 * 0.4], rtol=1e-3)


def test_torque_about_the_com_is_the_lever_arm_cross_the_force() -> None:
    rot = rotvec_to_matrix([0.87, -1.12, -1.20])  # the paper's start orientation
    point = np.array([0.22, -0.0145, 0.07])
    force = np.array([0.0, 0.0, 10.0])
    push = Push(start_s=0.0, duration_s=1.0, force=force, point=point, profile="raised_cosine")
    w = OperatorPushes([push], COM).wrench(0.5, rot)  # mid-push: s = 1, the peak
    np.testing.assert_allclose(w[:3], force, atol=1e-12)
    tau_com = w[3:] - np.cross(rot @ COM, w[:3])  # Eq. 13 written out
    np.testing.assert_allclose(tau_com, np.cross(rot @ (point - COM), force), atol=1e-12)
    assert np.linalg.norm(tau_com) > 1.0  # a 0.12 m lever on 10 N: not a push through the CoM
