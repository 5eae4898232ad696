"""What one admittance-law step reports: every stage of it. No I/O."""

from __future__ import annotations

from dataclasses import dataclass

from control.law.vectors import Vec3, Vec6


@dataclass(slots=True)
class StepResult:
    """Every stage of one controller step (units N, N·m, m/s, rad/s, m, rad; ``{W}`` axes, torque about the TCP)."""

    unbiased: Vec6  # w − bias
    spike_rejected: bool  # the sample was rejected (spike or non-finite) and replaced by zeros
    deadband: Vec6  # after Eq. 7
    force_counter: int  # Eq. 8, after this step's update
    torque_counter: int
    confirmed: Vec6  # after the counters' gating (torque also gated on the force)
    filtered: Vec6  # after the EMA (Eq. 9): the model's input
    velocity: Vec3  # model v after this step (β applied)
    angular_velocity: Vec3  # model ω after this step (β applied)
    pose: Vec6  # model pose after this step: the servoL target, [x, y, z, rx, ry, rz]
    brake_factor: float  # β (Eq. 16) used this step
    force_confirmed: bool  # force counter saturated: contact
    torque_confirmed: bool  # torque passed (its counter and the force counter saturated)
