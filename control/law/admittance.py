"""The paper's admittance controller (Section 2.3) as pure, deterministic code: state in, command out, no I/O.

The law apart from the plumbing (in the style of ros2_controllers' admittance controller): the real-time loop
(:mod:`control.runner`) reads the robot, calls :meth:`AdmittanceController.step` and sends the pose it returns.

Pipeline of one step at rate ``f`` (``dt = 1/f`` s), all vectors in ``{W}``, torques about the TCP unless said:

1. **Bias** (N, N·m): ``w_u = w − w_bias``; ``w_bias`` is the mean of ``bias_samples`` readings at rest
   (:func:`calibrate_bias`, which refuses when the readings vary: someone is touching the mock-up).
2. **Spike rejection**: a sample with ``‖F_u‖ > 50 N`` or ``‖τ_u‖ > 8 N·m`` (or any non-finite component) is
   rejected whole and replaced by zeros, so it counts as "no contact" in the counters.
3. **Deadband, per axis** (Eq. 7): ``x_dead = x if |x| ≥ x_db else 0`` with ``F_db = 2.5 N``, ``τ_db = 0.20 N·m``.
4. **Confirmation counters** (Eq. 8), one for force, one for torque:
   ``c ← min(c + 1, N_conf)`` when any deadbanded component of the channel is non-zero, else ``c ← max(c − 2, 0)``.
   The counter is updated first, then the channel passes when ``c = N_conf``: sustained contact passes on its
   ``N_conf``-th consecutive above-threshold sample (8 steps = 64 ms at 125 Hz); the torque passes only while the
   force counter is saturated too.
5. **EMA** (Eq. 9): ``w_filt ← α·w_conf + (1 − α)·w_filt`` with ``α = 1.5·α0`` while the model speed ``‖v‖``
   (before this step) is below 5 mm/s, ``0.4·α0`` above; ``α0 = 0.06`` force, ``0.03`` torque (per step at 125 Hz;
   :meth:`ControllerParams.at_rate` rescales ``α0``). With ``ema_reset_unconfirmed`` (the default) a channel's
   filtered output and state are zero while the channel is not confirmed, so nothing reaches the integrator during a
   coast, as the paper's Sections 3–4 state ("no torque is forwarded to the rigid-body integrator", "no spurious
   translational inputs reach the rigid-body integrator", the filtered force "drops to zero once the confirmation
   counter clears", Simulation B with ``F_filt = 0`` from coast entry). Without it, Eq. 9 read literally lets the
   filtered wrench decay with ``(1 − α)^k`` after the counter drops (0.33 s for the force at speed), which keeps
   accelerating the body into the coast.
6. **Singularity brake** (Eq. 16, :func:`brake_factor`): ``β = min(β_vel, β_elbow, β_wrist) ∈ [0, 1]``.
7. **Floating body** (:class:`FloatingBodyModel`), translation (Eqs. 10–11) and rotation (Eqs. 12–15), then
   ``β`` and the integration of the pose (position explicitly, orientation exactly on SO(3)).

Determinism: every stage is plain Python float arithmetic in a fixed order (no numpy in the step, no threads, no
time), so the same inputs give the same bits. Logs write floats with ``repr``, which reads back exactly, hence
:func:`replay_model` fed a log's ``wrench_filtered_*`` and ``brake_factor`` from the sidecar's ``initial_pose``
reproduces its ``model_pose_*`` bit for bit (the paper's Simulation A, RMS 0.0 mm).

Late periods: a sample that stands for ``n`` elapsed periods (``periods`` of :meth:`AdmittanceController.step`, the
log's ``model_periods``) runs the pipeline ``n`` times on that sample, so the body's time is the robot's time; such a
log is reproduced bit for bit by :func:`replay_controller` from its raw columns (the filtered wrench of the runs in
between is not logged).
Plain floats are also for speed: numpy on 3-vectors costs ~100 µs a step; this costs a few µs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.config import ControllerParams
from control.payload import InertialParams
from control.robot.interface import RobotError
from trajectories.ur10e import UR10eModel

Vec3 = tuple[float, float, float]
Vec6 = tuple[float, float, float, float, float, float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)
ZERO6: Vec6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

# Quaternion sign flip threshold: the orientation is kept as a unit quaternion whose sign follows the motion
# continuously (so the logged rotation vector does not jump at θ = π, where the home pose sits); it is flipped
# only when w < −cos(π/4), i.e. when the rotation-vector angle would exceed 3π/2.
_FLIP_W = -math.cos(math.pi / 4.0)


class BiasCalibrationError(RobotError):
    """The static bias could not be calibrated: the wrench varied too much at rest (someone touching), or bad data."""


# ------------------------------------------------------------------------------------------------------ results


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


@dataclass(frozen=True)
class BiasEstimate:
    """Result of :func:`calibrate_bias`: the bias (N, N·m) and how the readings varied meanwhile."""

    bias: Vec6
    std: Vec6  # per axis, of the samples used
    samples: int  # samples used
    rejected: int  # samples left out as electrical spikes

    def as_dict(self) -> dict[str, object]:
        return {"wrench": list(self.bias), "std": list(self.std), "samples": self.samples,
                "spikes_rejected": self.rejected}


# ------------------------------------------------------------------------------------------------------ bias


def calibrate_bias(samples: ArrayLike, params: ControllerParams) -> BiasEstimate:
    """Static bias: the mean of wrench readings taken at rest (N, N·m; Section 2.3: 500 samples, 4 s at 125 Hz).

    Single electrical spikes (a sample farther than ``force_spike`` N / ``torque_spike`` N·m from the median) are
    left out, up to 2 % of the samples. Then, if any force axis has a standard deviation above
    ``bias_max_force_std`` (or torque above ``bias_max_torque_std``), the mock-up was not at rest (someone touching
    it): :class:`BiasCalibrationError` instead of a bias calibrated on a push.
    """
    arr = np.asarray(samples, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 6 or arr.shape[0] < 2:
        raise BiasCalibrationError(f"bias calibration needs N ≥ 2 wrench samples of 6 values, got shape {arr.shape}")
    finite = np.all(np.isfinite(arr), axis=1)
    if not np.all(finite):
        raise BiasCalibrationError(f"bias calibration: {int(np.sum(~finite))} of {len(arr)} wrench samples are not "
                                   "finite (NaN or missing): check the F/T sensor, then restart")
    median = np.median(arr, axis=0)
    dev = arr - median
    spike = (np.linalg.norm(dev[:, :3], axis=1) > params.force_spike) | (
        np.linalg.norm(dev[:, 3:], axis=1) > params.torque_spike)
    n_spike = int(np.sum(spike))
    if n_spike > max(1, int(0.02 * len(arr))):
        raise BiasCalibrationError(f"bias calibration: {n_spike} of {len(arr)} samples are spikes "
                                   f"(> {params.force_spike:g} N or {params.torque_spike:g} N·m from the median): "
                                   "the mock-up was hit or the sensor is faulty; restart with the mock-up at rest")
    used = arr[~spike]
    std = used.std(axis=0)
    f_std, t_std = float(std[:3].max()), float(std[3:].max())
    if f_std > params.bias_max_force_std or t_std > params.bias_max_torque_std:
        raise BiasCalibrationError(
            f"bias calibration refused: the wrench varied at rest (force std {f_std:.3f} N, limit "
            f"{params.bias_max_force_std:g} N; torque std {t_std:.4f} N·m, limit {params.bias_max_torque_std:g} N·m): "
            "someone is touching the mock-up or the arm is moving; let go of it and restart")
    mean = used.mean(axis=0)
    return BiasEstimate(tuple(float(x) for x in mean), tuple(float(x) for x in std),  # type: ignore[arg-type]
                        int(len(used)), n_spike)


# ------------------------------------------------------------------------------------------ wrench conditioner


class WrenchConditioner:
    """Spike rejection, deadband (Eq. 7), confirmation counters (Eq. 8) and the velocity-dependent EMA (Eq. 9).

    State: the two counters and the filtered wrench. Input: the bias-corrected wrench and the model speed.
    """

    __slots__ = ("params", "force_counter", "torque_counter", "filtered", "_fspike2", "_tspike2", "_fdb", "_tdb",
                 "_n", "_speed_thr", "_af_lo", "_af_hi", "_at_lo", "_at_hi", "_reset")

    def __init__(self, params: ControllerParams) -> None:
        self.params = params
        self._fspike2 = params.force_spike * params.force_spike
        self._tspike2 = params.torque_spike * params.torque_spike
        self._fdb = params.force_deadband
        self._tdb = params.torque_deadband
        self._n = int(params.confirmation_steps)
        self._speed_thr = params.ema_speed_threshold
        self._af_lo = params.ema_low_speed_gain * params.force_ema_alpha
        self._af_hi = params.ema_high_speed_gain * params.force_ema_alpha
        self._at_lo = params.ema_low_speed_gain * params.torque_ema_alpha
        self._at_hi = params.ema_high_speed_gain * params.torque_ema_alpha
        self._reset = bool(params.ema_reset_unconfirmed)
        self.reset()

    def reset(self) -> None:
        """Counters to zero, filtered wrench to zero."""
        self.force_counter = 0
        self.torque_counter = 0
        self.filtered: Vec6 = ZERO6

    def calibrate_bias(self, samples: ArrayLike) -> BiasEstimate:
        """:func:`calibrate_bias` with this conditioner's parameters."""
        return calibrate_bias(samples, self.params)

    def step(self, unbiased: Sequence[float], model_speed: float
             ) -> tuple[bool, Vec6, int, int, Vec6, Vec6, bool, bool]:
        """One sample through the stages 2–5 of the module docstring.

        Args:
            unbiased: ``[Fx, Fy, Fz, τx, τy, τz]`` minus the bias (N, N·m).
            model_speed: ``‖v‖`` of the floating-body model before this step (m/s): selects the EMA coefficient.

        Returns:
            ``(spike_rejected, deadband, force_counter, torque_counter, confirmed, filtered, force_ok, torque_ok)``.
        """
        fx, fy, fz, tx, ty, tz = unbiased
        f2 = fx * fx + fy * fy + fz * fz
        t2 = tx * tx + ty * ty + tz * tz
        # `not (a <= b)` is also True for NaN: a non-finite sample is rejected like a spike.
        rejected = not (f2 <= self._fspike2 and t2 <= self._tspike2)
        if rejected:
            fx = fy = fz = tx = ty = tz = 0.0
        fdb, tdb = self._fdb, self._tdb
        # Eq. 7, per axis.
        fx = fx if abs(fx) >= fdb else 0.0
        fy = fy if abs(fy) >= fdb else 0.0
        fz = fz if abs(fz) >= fdb else 0.0
        tx = tx if abs(tx) >= tdb else 0.0
        ty = ty if abs(ty) >= tdb else 0.0
        tz = tz if abs(tz) >= tdb else 0.0
        # Eq. 8: +1 while the channel has a non-zero component, −2 otherwise, within [0, N_conf].
        n = self._n
        if fx != 0.0 or fy != 0.0 or fz != 0.0:
            cf = self.force_counter + 1
            cf = n if cf > n else cf
        else:
            cf = self.force_counter - 2
            cf = 0 if cf < 0 else cf
        if tx != 0.0 or ty != 0.0 or tz != 0.0:
            ct = self.torque_counter + 1
            ct = n if ct > n else ct
        else:
            ct = self.torque_counter - 2
            ct = 0 if ct < 0 else ct
        self.force_counter, self.torque_counter = cf, ct
        force_ok = cf == n
        torque_ok = force_ok and ct == n
        dead: Vec6 = (fx, fy, fz, tx, ty, tz)
        cfx, cfy, cfz = (fx, fy, fz) if force_ok else ZERO3
        ctx, cty, ctz = (tx, ty, tz) if torque_ok else ZERO3
        # Eq. 9 with the speed-dependent α.
        if model_speed < self._speed_thr:
            af, at = self._af_lo, self._at_lo
        else:
            af, at = self._af_hi, self._at_hi
        bf, bt = 1.0 - af, 1.0 - at
        p0, p1, p2, p3, p4, p5 = self.filtered
        if self._reset:  # an unconfirmed channel outputs zero and restarts from zero
            if not force_ok:
                p0 = p1 = p2 = 0.0
                af = 0.0
            if not torque_ok:
                p3 = p4 = p5 = 0.0
                at = 0.0
        filt: Vec6 = (af * cfx + bf * p0, af * cfy + bf * p1, af * cfz + bf * p2,
                      at * ctx + bt * p3, at * cty + bt * p4, at * ctz + bt * p5)
        self.filtered = filt
        return rejected, dead, cf, ct, (cfx, cfy, cfz, ctx, cty, ctz), filt, force_ok, torque_ok


# ------------------------------------------------------------------------------------------------- brake


def _zone(margin: float, start: float, stop: float) -> float:
    """1 at ``margin ≥ start``, 0 at ``margin ≤ stop``, linear between (rad)."""
    if margin >= start:
        return 1.0
    if margin <= stop:
        return 0.0
    return (margin - stop) / (start - stop)


def brake_factor(q: Sequence[float], qd: Sequence[float], params: ControllerParams) -> float:
    """Singularity brake β (Eq. 16): ``β = min(β_vel, β_elbow, β_wrist) ∈ [0, 1]``.

    * ``β_vel``: 1 at ``‖q̇‖ ≤ 0.6 rad/s``, 0 at ``‖q̇‖ ≥ 1.5 rad/s``, linear between (``brake_joint_speed``).
    * ``β_elbow``: on the elbow q3's distance from its straight-arm singularities 0 and ±π
      (:meth:`UR10eModel.elbow_margin`): 1 beyond 0.12 rad, 0 within 0.05 rad, linear between (``brake_zone``).
    * ``β_wrist``: the same on wrist q5's distance from 0 and ±π (:meth:`UR10eModel.wrist_margin`).

    A non-finite joint reading gives β = 0 (stop rather than move on bad data).
    """
    s2 = 0.0
    for x in qd:
        s2 += x * x
    speed = math.sqrt(s2)
    lo, hi = params.brake_joint_speed
    if speed <= lo:
        b_vel = 1.0
    elif speed >= hi:
        b_vel = 0.0
    else:
        b_vel = (hi - speed) / (hi - lo)
    start, stop = params.brake_zone
    b = min(b_vel, _zone(UR10eModel.elbow_margin(q), start, stop), _zone(UR10eModel.wrist_margin(q), start, stop))
    return b if b >= 0.0 else 0.0  # NaN → 0


# --------------------------------------------------------------------------------------- quaternion helpers


def rotvec_to_quat(rotvec: Sequence[float]) -> tuple[float, float, float, float]:
    """Unit quaternion ``(w, x, y, z)`` of a rotation vector ``θ·u`` (rad): ``(cos θ/2, sin θ/2 · u)``."""
    rx, ry, rz = (float(v) for v in rotvec)
    theta = math.sqrt(rx * rx + ry * ry + rz * rz)
    half = 0.5 * theta
    # sin(θ/2)/θ, by its series below 1e-4 rad where the division loses digits.
    k = math.sin(half) / theta if theta > 1e-4 else 0.5 - theta * theta / 48.0
    return (math.cos(half), k * rx, k * ry, k * rz)


def quat_to_rotvec(q: tuple[float, float, float, float]) -> Vec3:
    """Rotation vector ``2·atan2(‖v‖, w)·v/‖v‖`` (rad) of a unit quaternion; the angle is in [0, 2π) and follows
    the quaternion's sign (``w < 0`` gives an angle above π)."""
    w, x, y, z = q
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        k = 2.0 / w  # θ ≈ 2·s/w: rotvec ≈ 2·v/w
    else:
        k = 2.0 * math.atan2(s, w) / s
    return (k * x, k * y, k * z)


def quat_to_matrix(q: tuple[float, float, float, float]) -> tuple[float, ...]:
    """Row-major 3×3 rotation matrix of a unit quaternion ``(w, x, y, z)``."""
    w, x, y, z = q
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return (1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy),
            2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx),
            2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy))


# --------------------------------------------------------------------------------------------- floating body


def _vec3(v: Sequence[float], name: str) -> Vec3:
    out = tuple(float(x) for x in v)
    if len(out) != 3 or not all(math.isfinite(x) for x in out):
        raise ValueError(f"{name} must be 3 finite numbers, got {v!r}")
    return out  # type: ignore[return-value]


class FloatingBodyModel:
    """The emulated free-floating body: Eqs. 10–15 of the paper, then the brake, then the pose integration.

    Per step, with ``F, τ`` the filtered wrench (world axes, τ about the TCP), ``R`` the current orientation,
    ``c`` the CoM in ``{T}`` (m), ``I_B`` the FULL 3×3 inertia about the CoM in ``{B}`` = ``{T}`` axes (kg·m²):

    * Eq. 10–11: ``a = (F − b_t·v)/m``;  ``v' = (v + a·dt)·λ_t``; then ``‖v'‖ ≤ v_max`` (0.2 m/s) by scaling.
    * Eq. 12: ``I_W = R·I_B·Rᵀ``.  Eq. 13: ``τ_CoM = τ − r_com × F`` with ``r_com = R·c``.
    * Eq. 14: ``α = I_W⁻¹·[τ_CoM − ω × (I_W·ω)]``.  Eq. 15: ``ω' = (ω + α·dt)·λ_r``; then ``‖ω'‖ ≤ ω_max`` (0.5 rad/s).
      Computed in body axes, which is the same expression exactly: with ``ω_B = Rᵀω`` and ``τ_B = Rᵀτ_CoM``,
      ``α = R·I_B⁻¹·[τ_B − ω_B × (I_B·ω_B)]`` since ``I_W⁻¹ = R·I_B⁻¹·Rᵀ`` and ``R(a × b) = Ra × Rb``.
    * Brake (Eq. 16): ``v ← β·v'``, ``ω ← β·ω'``. **The state keeps the scaling**: β multiplies the velocities that
      are stored and carried into the next step (a brake removes the emulated momentum; with β = 1, as far from
      singularities, nothing changes), and those same scaled velocities are integrated below and logged.
    * Pose: ``p ← p + v·dt`` (the new, braked velocity: semi-implicit Euler);
      ``R ← exp([ω·dt]×)·R``, exact on SO(3) for ω constant over the step (as
      :func:`trajectories.frames.integrate_rotation`), kept as a unit quaternion renormalised each step.

    The pose is reported as a ur_rtde pose whose rotation vector is continuous along the motion (no jump between
    ``θ·u`` and ``−(2π − θ)·u`` when the angle crosses π, as it does at the home pose); its angle stays below 3π/2.
    """

    __slots__ = ("payload", "params", "_m", "_b", "_dt", "_lt", "_lr", "_vmax", "_wmax", "_c", "_ib", "_ibinv",
                 "_p", "_q", "_v", "_w", "_rotvec", "steps")

    def __init__(self, payload: InertialParams, params: ControllerParams, pose0: Sequence[float]) -> None:
        self.payload = payload
        self.params = params
        self._m = float(payload.mass)
        self._b = float(params.translational_damping)
        self._dt = 1.0 / float(params.rate_hz)
        self._lt = float(params.translational_decay)
        self._lr = float(params.rotational_decay)
        self._vmax = float(params.max_speed)
        self._wmax = float(params.max_angular_speed)
        self._c = tuple(float(x) for x in payload.com)
        ib = np.asarray(payload.inertia, dtype=float)
        self._ib = tuple(float(x) for x in ib.ravel())
        self._ibinv = tuple(float(x) for x in np.linalg.inv(ib).ravel())
        self.reset(pose0)

    def reset(self, pose0: Sequence[float], velocity: Sequence[float] = ZERO3,
              angular_velocity: Sequence[float] = ZERO3) -> None:
        """Restart from ``pose0`` (ur_rtde pose) with the given ``v`` (m/s) and ``ω`` (rad/s), world axes."""
        p = [float(x) for x in pose0]
        if len(p) != 6 or not all(math.isfinite(x) for x in p):
            raise ValueError(f"pose0 must be 6 finite numbers [x, y, z, rx, ry, rz], got {pose0!r}")
        self._p = (p[0], p[1], p[2])
        q = rotvec_to_quat(p[3:])
        if q[0] < _FLIP_W:
            q = (-q[0], -q[1], -q[2], -q[3])
        self._q = q
        self._rotvec = (p[3], p[4], p[5])
        self._v = _vec3(velocity, "velocity")
        self._w = _vec3(angular_velocity, "angular_velocity")
        self.steps = 0

    # ---- accessors
    def pose(self) -> Vec6:
        """Current pose ``[x, y, z, rx, ry, rz]`` (m, rad): the servoL target."""
        return self._p + self._rotvec  # type: ignore[return-value]

    @property
    def velocity(self) -> Vec3:
        """``v`` (m/s, world)."""
        return self._v  # type: ignore[return-value]

    @velocity.setter
    def velocity(self, v: Sequence[float]) -> None:
        self._v = _vec3(v, "velocity")

    @property
    def angular_velocity(self) -> Vec3:
        """``ω`` (rad/s, world)."""
        return self._w  # type: ignore[return-value]

    @angular_velocity.setter
    def angular_velocity(self, w: Sequence[float]) -> None:
        self._w = _vec3(w, "angular_velocity")

    def set_velocity(self, velocity: Sequence[float], angular_velocity: Sequence[float]) -> None:
        """Set ``v`` (m/s) and ``ω`` (rad/s), world axes, keeping the pose (e.g. a coast-entry reset)."""
        self.velocity = velocity
        self.angular_velocity = angular_velocity

    @property
    def speed(self) -> float:
        """``‖v‖`` (m/s)."""
        vx, vy, vz = self._v
        return math.sqrt(vx * vx + vy * vy + vz * vz)

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        """Orientation ``(w, x, y, z)`` of ``{T}`` in ``{W}``."""
        return self._q

    def rotation_matrix(self) -> NDArray[np.float64]:
        """Orientation ``R`` as a 3×3 array (for callers; the step does not use numpy)."""
        return np.array(quat_to_matrix(self._q)).reshape(3, 3)

    # ---- the law
    def step(self, wrench_filtered: Sequence[float], brake_factor: float = 1.0) -> None:
        """Advance one period ``dt`` under the filtered wrench ``[F (N), τ about the TCP (N·m)]`` (world axes).

        ``brake_factor`` is β ∈ [0, 1] (clamped; NaN counts as 0). A non-finite wrench raises ``ValueError``
        (the conditioner never produces one).
        """
        fx, fy, fz, tx, ty, tz = wrench_filtered
        chk = fx + fy + fz + tx + ty + tz
        if chk - chk != 0.0:
            raise ValueError(f"non-finite filtered wrench {tuple(wrench_filtered)!r}")
        beta = float(brake_factor)
        beta = (beta if beta <= 1.0 else 1.0) if beta >= 0.0 else 0.0
        m, b, dt = self._m, self._b, self._dt
        # Eqs. 10–11.
        vx, vy, vz = self._v
        ax = (fx - b * vx) / m
        ay = (fy - b * vy) / m
        az = (fz - b * vz) / m
        lt = self._lt
        vx = (vx + ax * dt) * lt
        vy = (vy + ay * dt) * lt
        vz = (vz + az * dt) * lt
        s2 = vx * vx + vy * vy + vz * vz
        vmax = self._vmax
        if s2 > vmax * vmax:
            k = vmax / math.sqrt(s2)
            vx, vy, vz = vx * k, vy * k, vz * k
        # Eq. 12–13: R, r_com = R·c, τ_CoM = τ − r_com × F.
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_to_matrix(self._q)
        cx, cy, cz = self._c
        rx = r00 * cx + r01 * cy + r02 * cz
        ry = r10 * cx + r11 * cy + r12 * cz
        rz = r20 * cx + r21 * cy + r22 * cz
        tcx = tx - (ry * fz - rz * fy)
        tcy = ty - (rz * fx - rx * fz)
        tcz = tz - (rx * fy - ry * fx)
        # Eq. 14 in body axes: ω_B = Rᵀω, τ_B = Rᵀτ_CoM, α_B = I_B⁻¹[τ_B − ω_B × I_B ω_B], α = R α_B.
        wx, wy, wz = self._w
        bwx = r00 * wx + r10 * wy + r20 * wz
        bwy = r01 * wx + r11 * wy + r21 * wz
        bwz = r02 * wx + r12 * wy + r22 * wz
        i00, i01, i02, i10, i11, i12, i20, i21, i22 = self._ib
        hx = i00 * bwx + i01 * bwy + i02 * bwz
        hy = i10 * bwx + i11 * bwy + i12 * bwz
        hz = i20 * bwx + i21 * bwy + i22 * bwz
        ex = (r00 * tcx + r10 * tcy + r20 * tcz) - (bwy * hz - bwz * hy)
        ey = (r01 * tcx + r11 * tcy + r21 * tcz) - (bwz * hx - bwx * hz)
        ez = (r02 * tcx + r12 * tcy + r22 * tcz) - (bwx * hy - bwy * hx)
        j00, j01, j02, j10, j11, j12, j20, j21, j22 = self._ibinv
        abx = j00 * ex + j01 * ey + j02 * ez
        aby = j10 * ex + j11 * ey + j12 * ez
        abz = j20 * ex + j21 * ey + j22 * ez
        alx = r00 * abx + r01 * aby + r02 * abz
        aly = r10 * abx + r11 * aby + r12 * abz
        alz = r20 * abx + r21 * aby + r22 * abz
        # Eq. 15.
        lr = self._lr
        wx = (wx + alx * dt) * lr
        wy = (wy + aly * dt) * lr
        wz = (wz + alz * dt) * lr
        w2 = wx * wx + wy * wy + wz * wz
        wmax = self._wmax
        if w2 > wmax * wmax:
            k = wmax / math.sqrt(w2)
            wx, wy, wz = wx * k, wy * k, wz * k
            w2 = wx * wx + wy * wy + wz * wz
        # Eq. 16: β scales both velocities before integration, and the state keeps the scaling.
        vx, vy, vz = vx * beta, vy * beta, vz * beta
        wx, wy, wz = wx * beta, wy * beta, wz * beta
        w2 = w2 * (beta * beta)
        self._v = (vx, vy, vz)
        self._w = (wx, wy, wz)
        # Position: p ← p + v·dt.
        px, py, pz = self._p
        self._p = (px + vx * dt, py + vy * dt, pz + vz * dt)
        # Orientation: q ← exp(ω·dt/2) ⊗ q (world-frame increment on the left), renormalised.
        theta = math.sqrt(w2) * dt
        half = 0.5 * theta
        if theta > 1e-4:
            k = math.sin(half) / theta * dt
        else:
            k = (0.5 - theta * theta / 48.0) * dt
        dw, dx, dy, dz = math.cos(half), k * wx, k * wy, k * wz
        qw, qx, qy, qz = self._q
        nw = dw * qw - dx * qx - dy * qy - dz * qz
        nx = dw * qx + dx * qw + dy * qz - dz * qy
        ny = dw * qy - dx * qz + dy * qw + dz * qx
        nz = dw * qz + dx * qy - dy * qx + dz * qw
        n = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        q = (nw * n, nx * n, ny * n, nz * n)
        if q[0] < _FLIP_W:
            q = (-q[0], -q[1], -q[2], -q[3])
        self._q = q
        self._rotvec = quat_to_rotvec(q)
        self.steps += 1


# ------------------------------------------------------------------------------------------------ controller


class AdmittanceController:
    """The full pipeline: bias → :class:`WrenchConditioner` → :class:`FloatingBodyModel`, with :func:`brake_factor`.

    Args:
        payload: the mock-up's inertial parameters (mass, CoM in ``{T}``, full inertia about the CoM).
        params: controller parameters at the loop's rate (:meth:`ControllerParams.at_rate`).
        pose0: initial model pose (the flange pose at the start), ur_rtde pose.
        bias: static wrench bias ``[F, τ]`` (N, N·m) from :func:`calibrate_bias`.
    """

    __slots__ = ("payload", "params", "bias", "conditioner", "model", "push_phase")

    def __init__(self, payload: InertialParams, params: ControllerParams, pose0: Sequence[float],
                 bias: Sequence[float] | BiasEstimate = ZERO6) -> None:
        if isinstance(bias, BiasEstimate):
            bias = bias.bias
        b = tuple(float(x) for x in bias)
        if len(b) != 6 or not all(math.isfinite(x) for x in b):
            raise ValueError(f"bias must be 6 finite numbers, got {bias!r}")
        self.payload = payload
        self.params = params
        self.bias: Vec6 = b  # type: ignore[assignment]
        self.conditioner = WrenchConditioner(params)
        self.model = FloatingBodyModel(payload, params, pose0)
        # Issue 8 (docs/push-phase.md): the improved push phase only when asked for; off = the paper, bit for bit.
        self.push_phase = None
        if params.inertial_compensation:
            from control.law.push_phase.compensation import PushPhasePipeline

            self.push_phase = PushPhasePipeline(payload, params)
            self.conditioner = self.push_phase.conditioner

    def step(self, wrench: Sequence[float], q: Sequence[float], qd: Sequence[float], periods: int = 1) -> StepResult:
        """One control step: the wrench read (``actual_TCP_force``: N, N·m), joints ``q`` (rad), ``q̇`` (rad/s).

        ``periods`` is how many control periods this sample stands for: 1 on time; ``n > 1`` after a late period, when
        the robot's clock says ``n·dt`` passed since the last sample. The whole pipeline then runs ``n`` times on this
        sample (the samples that were never read are taken equal to it, a zero-order hold), so the emulated body
        keeps the impulse ``F·n·dt`` and the counters, filters and decays keep the robot's time. Returns the last run.
        """
        w0, w1, w2, w3, w4, w5 = wrench
        b0, b1, b2, b3, b4, b5 = self.bias
        unbiased: Vec6 = (w0 - b0, w1 - b1, w2 - b2, w3 - b3, w4 - b4, w5 - b5)
        while periods > 1:
            self._step_unbiased(unbiased, q, qd)
            periods -= 1
        return self._step_unbiased(unbiased, q, qd)

    def _step_unbiased(self, unbiased: Vec6, q: Sequence[float], qd: Sequence[float]) -> StepResult:
        if self.push_phase is not None:
            return self.push_phase.step(self, unbiased, q, qd)
        model = self.model
        rejected, dead, cf, ct, conf, filt, f_ok, t_ok = self.conditioner.step(unbiased, model.speed)
        beta = brake_factor(q, qd, self.params)
        model.step(filt, beta)
        return StepResult(unbiased, rejected, dead, cf, ct, conf, filt, model._v, model._w,  # noqa: SLF001
                          model._p + model._rotvec, beta, f_ok, t_ok)  # noqa: SLF001


# ----------------------------------------------------------------------------------------------------- replay


def replay_model(payload: InertialParams, params: ControllerParams, pose0: Sequence[float],
                 wrench_filtered: ArrayLike, brake: ArrayLike
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Simulation A: the logged filtered wrench ``(N, 6)`` and brake factors ``(N,)`` through a fresh
    :class:`FloatingBodyModel` from ``pose0``.

    Returns ``(poses (N, 6), velocities (N, 3), angular_velocities (N, 3))``, row ``k`` being the state after step
    ``k`` — what the log's ``model_pose_*``, ``model_velocity_*``, ``model_angular_velocity_*`` hold; equal to them
    bit for bit when ``params`` are the run's (the sidecar's config at the sidecar's rate) and ``pose0`` its
    ``initial_pose``.
    """
    wf = np.asarray(wrench_filtered, dtype=float)
    br = np.asarray(brake, dtype=float).reshape(-1)
    if wf.ndim != 2 or wf.shape[1] != 6 or len(br) != len(wf):
        raise ValueError(f"wrench_filtered must be (N, 6) and brake (N,), got {wf.shape} and {br.shape}")
    model = FloatingBodyModel(payload, params, pose0)
    poses, vels, omegas = [], [], []
    for w, beta in zip(wf.tolist(), br.tolist()):
        model.step(w, beta)
        poses.append(model.pose())
        vels.append(model.velocity)
        omegas.append(model.angular_velocity)
    return (np.array(poses, dtype=float).reshape(-1, 6), np.array(vels, dtype=float).reshape(-1, 3),
            np.array(omegas, dtype=float).reshape(-1, 3))


def replay_controller(payload: InertialParams, params: ControllerParams, pose0: Sequence[float],
                      bias: Sequence[float], wrench: ArrayLike, q: ArrayLike, qd: ArrayLike,
                      periods: ArrayLike | None = None) -> list[StepResult]:
    """The whole pipeline replayed from a log's raw inputs (``actual_TCP_force``, ``actual_q``, ``actual_qd``) and,
    when given, its ``model_periods`` column (periods each sample stood for; default 1 each)."""
    ctrl = AdmittanceController(payload, params, pose0, bias)
    w = np.asarray(wrench, dtype=float).tolist()
    qq = np.asarray(q, dtype=float).tolist()
    qqd = np.asarray(qd, dtype=float).tolist()
    n = [1] * len(w) if periods is None else _periods_array(periods, len(w))
    return [ctrl.step(a, b, c, k) for a, b, c, k in zip(w, qq, qqd, n)]


def _periods_array(periods: ArrayLike, rows: int) -> list[int]:
    arr = np.asarray(periods, dtype=float).reshape(-1)
    if len(arr) != rows:
        raise ValueError(f"periods must have one entry per row ({rows}), got {len(arr)}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 1) or np.any(arr != np.round(arr)):
        raise ValueError("periods must be whole numbers ≥ 1 (the log's model_periods column)")
    return [int(x) for x in arr]
