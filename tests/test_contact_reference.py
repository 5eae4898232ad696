"""The chaser's reference contact (MuJoCo, free target, no gravity) against the closed form of a linear
spring-dashpot between a fixed-speed probe and a free mass (derivation: control/robot/sim/contact_reference.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from control.config import ChaserParams
from control.payload import InertialParams
from control.robot.sim.contact_reference import reference_contacts

MASS = 7.148
BODY = InertialParams(MASS, np.array([0.1228, -0.0145, -0.0142]), np.diag([0.384, 0.505, 0.290]))
ROTATION = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # a flange pointing down, as at HOME_Q
ORIGIN = np.array([0.6, 0.17, 0.5])
SPEED = 0.05


def _oscillator(stiffness: float, damping: float, mass: float) -> tuple[float, float, float]:
    """(ζ, ω_d, ω) of the relative coordinate ``m δ̈ = −(K δ + D δ̇)``."""
    omega = math.sqrt(stiffness / mass)
    zeta = damping / (2.0 * math.sqrt(stiffness * mass))
    return zeta, omega * math.sqrt(1.0 - zeta * zeta), omega


def _strike(stiffness: float, zeta: float, offset: tuple[float, float, float] = (0.0, 0.0, 0.0)):
    damping = 2.0 * zeta * math.sqrt(stiffness * MASS)
    chaser = ChaserParams(touch_s=0.2, speed=SPEED, direction=np.array([-1.0, 0.0, 0.0]),
                          offset=np.array(offset), stiffness=stiffness, damping=damping, stroke_s=0.3)
    return chaser, reference_contacts(chaser, BODY, ROTATION, ORIGIN)


def test_light_damping_meets_the_textbook_restitution_and_duration():
    """ζ = 0.02: e = exp(−ζπ/√(1−ζ²)) and T = π/ω_d within 2 % (the push-only end differs by 2 asin ζ/π = 1.3 %)."""
    zeta = 0.02
    chaser, events = _strike(1.0e4, zeta)
    assert len(events) == 1
    _, omega_d, _ = _oscillator(chaser.stiffness, chaser.damping, MASS)
    ev = events[0]
    assert ev.restitution == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=0.02)
    assert ev.duration_s == pytest.approx(math.pi / omega_d, rel=0.02)
    assert ev.start_s == pytest.approx(chaser.touch_s, abs=2e-4)


@pytest.mark.parametrize("stiffness", [3.0e3, 3.0e4])
def test_push_only_contact_meets_its_closed_form(stiffness: float):
    """ζ = 0.2: the contact ends where K δ + D δ̇ = 0, ω_d t = π − 2 asin ζ, e = exp(−ζ(π − 2 asin ζ)/√(1−ζ²));
    the target leaves at v(1 + e): impulse m v (1 + e), energy ½ m v²(1 + e)², momentum = impulse."""
    zeta = 0.2
    chaser, events = _strike(stiffness, zeta)
    assert len(events) == 1
    _, omega_d, _ = _oscillator(chaser.stiffness, chaser.damping, MASS)
    ev = events[0]
    theta = math.pi - 2.0 * math.asin(zeta)
    e = math.exp(-zeta * theta / math.sqrt(1 - zeta**2))
    assert ev.restitution == pytest.approx(e, rel=0.02)
    assert ev.duration_s == pytest.approx(theta / omega_d, rel=0.02)
    # The textbook value (a contact that may pull) is 8 % lower here: the test tells the two apart.
    assert abs(ev.restitution - math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))) > 0.03
    v_after = SPEED * (1.0 + e)
    np.testing.assert_allclose(ev.impulse, [-MASS * v_after, 0.0, 0.0], rtol=0.02, atol=1e-9)
    np.testing.assert_allclose(ev.momentum, ev.impulse, rtol=1e-9, atol=1e-12)  # nothing else acts on the target
    assert ev.energy == pytest.approx(0.5 * MASS * v_after**2, rel=0.04)
    np.testing.assert_allclose(ev.angular_momentum, 0.0, atol=1e-9)


def test_offset_strike_spins_the_target_as_its_effective_mass_says():
    """Off the CoM by r: the relative coordinate has the effective mass 1/(1/m + (r×n)ᵀ I⁻¹ (r×n)) (small rotation
    over the contact), so e follows the push-only closed form at that mass; L about the CoM is r × J."""
    zeta_nominal, offset = 0.1, np.array([0.0, 0.06, 0.0])
    chaser, events = _strike(1.0e4, zeta_nominal, tuple(offset))
    assert len(events) == 1
    ev = events[0]
    n = chaser.direction
    com_w = ORIGIN + ROTATION @ BODY.com
    lever = (com_w + offset - chaser.face_distance * n) - com_w
    inertia_w = ROTATION @ BODY.inertia @ ROTATION.T
    rn = np.cross(lever, n)
    m_eff = 1.0 / (1.0 / MASS + rn @ np.linalg.solve(inertia_w, rn))
    zeta, _, _ = _oscillator(chaser.stiffness, chaser.damping, m_eff)
    e = math.exp(-zeta * (math.pi - 2.0 * math.asin(zeta)) / math.sqrt(1 - zeta**2))
    assert ev.restitution == pytest.approx(e, rel=0.02)
    np.testing.assert_allclose(ev.angular_momentum, np.cross(lever, ev.impulse), rtol=0.02, atol=1e-4)
    assert abs(ev.angular_momentum[2]) > 0.01  # the target spins about world z
