"""UR10e kinematics and dynamics as a pinocchio model built from UR's published e-series DH parameters.

Frames follow UR's own DH convention, so the flange frame ``tool0`` and the base frame are those of the
controller's ``actual_TCP_pose`` with a zero TCP offset (conventions: ``{T}`` is the flange).

Per DH row ``i`` (standard convention): ``T_i = Rz(q_i) · Tz(d_i) · Tx(a_i) · Rx(α_i)``. In the pinocchio model joint
``i`` turns about the z axis of DH frame ``i−1``, and the fixed placement to joint ``i+1`` is ``Tz(d_i)·Tx(a_i)·Rx(α_i)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from trajectories.frames import matrix_to_rotvec

DH_D: tuple[float, ...] = (0.1807, 0.0, 0.0, 0.17415, 0.11985, 0.11655)
"""DH offsets d_i (m)."""
DH_A: tuple[float, ...] = (0.0, -0.6127, -0.57155, 0.0, 0.0, 0.0)
"""DH lengths a_i (m)."""
DH_ALPHA: tuple[float, ...] = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
"""DH twists α_i (rad)."""
LINK_MASS: tuple[float, ...] = (7.369, 13.051, 3.989, 2.1, 1.98, 0.615)
"""Link masses (kg), UR's published values."""
LINK_COM: tuple[tuple[float, float, float], ...] = (
    (0.021, 0.0, 0.027),
    (0.38, 0.0, 0.158),
    (0.24, 0.0, 0.068),
    (0.0, 0.007, 0.018),
    (0.0, 0.007, 0.018),
    (0.0, 0.0, -0.026),
)
"""Link centres of mass in DH frame i (m), UR's published values."""

JOINT_POSITION_LIMIT = 2.0 * math.pi
"""Every UR10e joint turns ±360° (rad)."""
JOINT_SPEED_LIMIT: tuple[float, ...] = (2.0944, 2.0944, 3.1416, 3.1416, 3.1416, 3.1416)
"""Maximum joint speeds (rad/s): 120°/s for base and shoulder, 180°/s for the others."""


try:  # numpy's own gufunc behind np.linalg.solve, without its per-call checks (the IK runs every servoL command)
    from numpy.linalg import _umath_linalg as _ul

    _solve1 = _ul.solve1
except (ImportError, AttributeError):  # pragma: no cover - other numpy layouts
    _solve1 = None


def _newton_step(jac: NDArray[np.float64], error: NDArray[np.float64]) -> NDArray[np.float64]:
    """``J⁻¹ e`` (call inside ``np.errstate(all="ignore")``); a non-finite result (a singular ``J``) comes back
    as is and the caller takes :func:`_damped_step` instead."""
    if _solve1 is not None:
        return _solve1(jac, error)
    try:
        return np.linalg.solve(jac, error)
    except np.linalg.LinAlgError:
        return np.full(6, np.nan)


def _damped_step(jac: NDArray[np.float64], error: NDArray[np.float64]) -> NDArray[np.float64]:
    """Damped least-squares step ``Jᵀ(JJᵀ + 10⁻⁸·1)⁻¹ e``, for a numerically singular ``J``."""
    return jac.T @ np.linalg.solve(jac @ jac.T + 1e-8 * np.eye(6), error)


class IKError(ValueError):
    """No joint solution near the seed reaches the requested pose."""


@dataclass(frozen=True)
class JointLimits:
    """Joint position range (rad) and speed limits (rad/s), per joint."""

    position_min: NDArray[np.float64] = field(default_factory=lambda: np.full(6, -JOINT_POSITION_LIMIT))
    position_max: NDArray[np.float64] = field(default_factory=lambda: np.full(6, JOINT_POSITION_LIMIT))
    speed_max: NDArray[np.float64] = field(default_factory=lambda: np.array(JOINT_SPEED_LIMIT))


def _dh_placement(i: int) -> pin.SE3:
    """Fixed transform ``Tz(d_i)·Tx(a_i)·Rx(α_i)`` from joint frame i (after its rotation) to DH frame i."""
    ca, sa = math.cos(DH_ALPHA[i]), math.sin(DH_ALPHA[i])
    rot_x = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    return pin.SE3(rot_x, np.array([DH_A[i], 0.0, DH_D[i]]))


def _link_inertia(i: int, placement: pin.SE3) -> pin.Inertia:
    """Link inertia: a solid cylinder along the link of its published mass, centred at its published CoM."""
    mass = LINK_MASS[i]
    length = max(abs(DH_A[i]), 0.12)
    radius = 0.06
    ixx = mass * (3.0 * radius**2 + length**2) / 12.0
    izz = mass * radius**2 / 2.0
    com = placement.act(np.array(LINK_COM[i]))
    return pin.Inertia(mass, com, np.diag([izz, ixx, ixx]) if abs(DH_A[i]) > 0 else np.diag([ixx, ixx, izz]))


def build_model(payload_mass: float = 0.0, payload_com: ArrayLike = (0.0, 0.0, 0.0),
                payload_inertia: ArrayLike | None = None) -> pin.Model:
    """Pinocchio model of the UR10e arm with a ``tool0`` frame at the flange, carrying a rigid payload on its last
    link when ``payload_mass > 0``: mass (kg), CoM (m, ``{T}``), 3×3 inertia about the CoM (kg·m², ``{T}`` axes;
    zero when ``None``)."""
    model = pin.Model()
    model.name = "ur10e"
    parent = 0
    placement = pin.SE3.Identity()
    for i in range(6):
        joint_id = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        dh = _dh_placement(i)
        model.appendBodyToJoint(joint_id, _link_inertia(i, dh), pin.SE3.Identity())
        parent, placement = joint_id, dh
    model.addFrame(pin.Frame("tool0", parent, placement, pin.FrameType.OP_FRAME))
    model.lowerPositionLimit = np.full(6, -JOINT_POSITION_LIMIT)
    model.upperPositionLimit = np.full(6, JOINT_POSITION_LIMIT)
    model.velocityLimit = np.array(JOINT_SPEED_LIMIT)
    if payload_mass > 0.0:
        inertia = np.zeros((3, 3)) if payload_inertia is None else np.asarray(payload_inertia, dtype=float)
        body = pin.Inertia(float(payload_mass), np.asarray(payload_com, dtype=float), inertia)
        model.inertias[parent] += placement.act(body)
    return model


def joint_inertia_diagonal(q: ArrayLike, payload_mass: float = 0.0, payload_com: ArrayLike = (0.0, 0.0, 0.0),
                           payload_inertia: ArrayLike | None = None) -> NDArray[np.float64]:
    """Diagonal of the joint-space inertia matrix ``M(q)`` of the arm with the payload (kg·m², rigid links only)."""
    model = build_model(payload_mass, payload_com, payload_inertia)
    return np.diag(pin.crba(model, model.createData(), np.asarray(q, dtype=float))).copy()


HOME_Q: NDArray[np.float64] = np.array([0.0, -1.9, 1.9, -math.pi / 2, -math.pi / 2, 0.0])
"""A home configuration far from singularities: elbow bent, wrist 5 at −90°, flange pointing down (rad)."""


class UR10eModel:
    """Forward/inverse kinematics and Jacobians of the UR10e flange.

    Not thread-safe: each instance owns one ``pinocchio.Data``.
    """

    def __init__(self, limits: JointLimits | None = None) -> None:
        self.model = build_model()
        self.data = self.model.createData()
        self.tool_frame = self.model.getFrameId("tool0")
        self.limits = limits or JointLimits()

    def fk(self, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Flange ``(R, p)`` in ``{W}`` for joints ``q`` (rad)."""
        qv = np.asarray(q, dtype=float)
        pin.framesForwardKinematics(self.model, self.data, qv)
        placement = self.data.oMf[self.tool_frame]
        return placement.rotation.copy(), placement.translation.copy()

    def fk_pose(self, q: ArrayLike) -> NDArray[np.float64]:
        """Flange pose ``[x, y, z, rx, ry, rz]`` (m, rad) for joints ``q``."""
        rotation, position = self.fk(q)
        return np.concatenate([position, matrix_to_rotvec(rotation)])

    def jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """6×6 Jacobian mapping ``q̇`` to ``[v, ω]`` of the flange origin, world axes."""
        qv = np.asarray(q, dtype=float)
        return pin.computeFrameJacobian(self.model, self.data, qv, self.tool_frame, pin.LOCAL_WORLD_ALIGNED).copy()

    def tcp_twist(self, q: ArrayLike, qd: ArrayLike) -> NDArray[np.float64]:
        """``[v, ω]`` of the flange (m/s, rad/s, world axes) for joint speeds ``q̇``."""
        return self.jacobian(q) @ np.asarray(qd, dtype=float)

    def tcp_acceleration(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> NDArray[np.float64]:
        """Classical acceleration ``[a, α]`` of the flange origin (m/s², rad/s², world axes)."""
        qv, qdv, qddv = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
        pin.forwardKinematics(self.model, self.data, qv, qdv, qddv)
        pin.updateFramePlacement(self.model, self.data, self.tool_frame)
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, self.tool_frame, pin.LOCAL_WORLD_ALIGNED)
        # .vector is a view into `acc` with no reference to it: copy while `acc` is alive.
        return acc.vector.copy()  # [linear, angular]

    def ik(
        self,
        pose: ArrayLike,
        q_seed: ArrayLike,
        tolerance: float = 1e-10,
        max_iterations: int = 30,
    ) -> NDArray[np.float64]:
        """Joints reaching ``pose`` on the branch nearest ``q_seed`` (Newton iterations from the seed).

        Raises :class:`IKError` when the pose is out of reach or the iterations meet a singularity.
        """
        target = np.asarray(pose, dtype=float)
        # pin.exp3/log3 are the same maps as frames.rotvec_to_matrix/matrix_to_rotvec (tested), ~10× cheaper:
        # the simulator runs this once per servoL command.
        r_target = pin.exp3(target[3:])
        p_target = target[:3]
        model, data, frame = self.model, self.data, self.tool_frame
        q = np.array(q_seed, dtype=float)
        error = np.empty(6)
        tol2 = tolerance**2
        with np.errstate(all="ignore"):  # once per call, not per iteration: a singular J is handled below
            for _ in range(max_iterations):
                # computeFrameJacobian runs the kinematics pass and updates oMf[frame]: one call gives both.
                jac = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
                placement = data.oMf[frame]
                error[:3] = p_target - placement.translation
                error[3:] = pin.log3(r_target @ placement.rotation.T)
                if float(error @ error) < tol2:
                    return q
                step = _newton_step(jac, error)
                norm2 = float(step @ step)
                if not math.isfinite(norm2):
                    step = _damped_step(jac, error)
                    norm2 = float(step @ step)
                if norm2 > 0.25:
                    step *= 0.5 / math.sqrt(norm2)
                q = q + step
                # Newton converges quadratically: after a step this small the residual is ~norm² ≪ tolerance, so
                # the check pass can be skipped (a streamed servo target converges in 2 iterations instead of 3).
                if norm2 < 0.01 * tolerance:
                    return q
        raise IKError(
            f"no joint solution near q={np.round(np.asarray(q_seed), 3).tolist()} rad reaches pose "
            f"{np.round(target, 4).tolist()} (residual {math.sqrt(float(error @ error)):.2e} after "
            f"{max_iterations} iterations): the pose is out of reach or at a singularity"
        )

    @staticmethod
    def elbow_margin(q: ArrayLike) -> float:
        """Distance (rad) of the elbow q3 from its straight-arm singularities at 0 and ±π."""
        q3 = float(np.asarray(q)[2])
        wrapped = abs(math.remainder(q3, math.pi))
        return wrapped

    @staticmethod
    def wrist_margin(q: ArrayLike) -> float:
        """Distance (rad) of wrist q5 from its singularities at 0 and ±π (wrist axes 4 and 6 aligned)."""
        q5 = float(np.asarray(q)[4])
        return abs(math.remainder(q5, math.pi))
