"""The emulated free-floating body of the admittance law (paper Eqs. 10–15) and its pose integration, in plain
floats. Pure, deterministic, no I/O."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from control.config import ControllerParams
from control.law.vectors import ZERO3, Vec3, Vec6
from control.payload import InertialParams

# Quaternion sign flip threshold: the orientation is kept as a unit quaternion whose sign follows the motion
# continuously (so the logged rotation vector does not jump at θ = π, where the home pose sits); it is flipped
# only when w < −cos(π/4), i.e. when the rotation-vector angle would exceed 3π/2.
_FLIP_W = -math.cos(math.pi / 4.0)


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


def inverse_sym3(m: Sequence[float]) -> tuple[float, ...]:
    """Row-major inverse of a symmetric 3×3 matrix ``m`` (row-major, 9 floats), by cofactors: ``M⁻¹ = adj(M)/det M``,
    ``adj`` symmetric too, so six cofactors. For an inertia (positive definite) the relative error is a few ulp times
    its condition number, as LU's. ``det M`` zero or not finite raises ``numpy.linalg.LinAlgError``."""
    a, b, c, _, d, e, _, _, f = m  # [[a, b, c], [b, d, e], [c, e, f]]: the upper triangle is what is read
    c00 = d * f - e * e
    c01 = c * e - b * f
    c02 = b * e - c * d
    det = a * c00 + b * c01 + c * c02
    if det == 0.0 or det - det != 0.0:
        raise np.linalg.LinAlgError(f"inertia is singular or not finite (det {det!r}): {tuple(m)!r}")
    s = 1.0 / det
    i00, i01, i02 = c00 * s, c01 * s, c02 * s
    i11 = (a * f - c * c) * s
    i12 = (b * c - a * e) * s
    i22 = (a * d - b * b) * s
    return (i00, i01, i02, i01, i11, i12, i02, i12, i22)


def _mat_vec(m: Sequence[float], x: Sequence[float]) -> Vec3:
    """``M·x`` for a row-major 3×3 ``m``."""
    x0, x1, x2 = x
    return (m[0] * x0 + m[1] * x1 + m[2] * x2, m[3] * x0 + m[4] * x1 + m[5] * x2, m[6] * x0 + m[7] * x1 + m[8] * x2)


def _mat_t_vec(m: Sequence[float], x: Sequence[float]) -> Vec3:
    """``Mᵀ·x`` for a row-major 3×3 ``m``."""
    x0, x1, x2 = x
    return (m[0] * x0 + m[3] * x1 + m[6] * x2, m[1] * x0 + m[4] * x1 + m[7] * x2, m[2] * x0 + m[5] * x1 + m[8] * x2)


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

    def move(self, displacement: Sequence[float]) -> None:
        """Translate the pose by ``displacement`` (m, world), keeping the orientation and the velocities."""
        dx, dy, dz = _vec3(displacement, "displacement")
        px, py, pz = self._p
        self._p = (px + dx, py + dy, pz + dz)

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

    def change_payload(self, payload: InertialParams) -> None:
        """Take a new body (an online estimate) without a jump: the pose is kept, the linear momentum
        ``m·v`` and the angular momentum about the CoM ``I_W·ω`` carry over, as when mass is added to a floating
        body: ``v' = (m/m')·v``, ``ω' = I_W'⁻¹·I_W·ω`` with ``I_W = R·I_B·Rᵀ`` (world axes; the shift of the CoM
        relative to the flange is a change of the model's reference, not a motion, so it moves nothing).

        Computed in body axes, as :meth:`step` does, in plain floats (it runs inside one control period): since
        ``I_W'⁻¹ = R·I_B'⁻¹·Rᵀ`` and ``RᵀR = 1``, ``ω' = R·I_B'⁻¹·I_B·Rᵀω``, with ``I_B'⁻¹`` by cofactors
        (:func:`inverse_sym3`). An :class:`InertialParams` is taken as it is (its construction already checked and
        symmetrised it); anything else with ``mass``, ``com``, ``inertia`` is made one first. A singular or
        non-finite inertia raises ``numpy.linalg.LinAlgError`` (a ``ValueError``) and leaves the model as it was."""
        new = payload if isinstance(payload, InertialParams) else \
            InertialParams(payload.mass, payload.com, payload.inertia)
        (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = new.inertia.tolist()
        ib = (a00, a01, a02, a10, a11, a12, a20, a21, a22)
        ibinv = inverse_sym3(ib)
        mass = new.mass
        r = quat_to_matrix(self._q)
        k = self._m / mass
        vx, vy, vz = self._v
        self._v = (vx * k, vy * k, vz * k)
        self._w = _mat_vec(r, _mat_vec(ibinv, _mat_vec(self._ib, _mat_t_vec(r, self._w))))
        self.payload = new
        self._m = mass
        cx, cy, cz = new.com.tolist()
        self._c = (cx, cy, cz)
        self._ib = ib
        self._ibinv = ibinv

    # ---- the law
    # Over 80 lines on purpose: Eqs. 10–16 unrolled into scalars in the paper's order, the real-time loop's hot path
    # (no array allocation, no call per stage); the comments below mark each equation.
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
