"""The UR controller's servo on the simulated UR10e: streamed targets to a joint set-point the joints track. No I/O.

Per joint, every tick of length ``h`` (plain floats: 2× cheaper than numpy on 6-vectors):

* the joint target ``c(t)`` goes linearly from where it was when a command arrived to the command's joint target
  over the command's ``time`` (at least one tick), then holds: a 125 Hz stream is a continuous target at 500 Hz;
* a set-point ``q̈_s = ω²(c − q_s) − 2ω q̇_s`` with ``ω = 2/lookahead``, clamped to ±:data:`JOINT_ACCEL_MAX` — a
  critically damped follower whose ramp lag is the lookahead time (a real UR10e lags its servoj targets by about
  that);
* the joints ``q̈ = K_p(q_s⁺ − q) + K_d(q̇_s⁺ − q̇)``, ``K_p = gain`` (1/s²), ``K_d = 2√K_p``, clamped to
  ±:data:`SERVO_ACCEL_MAX`: velocity feed-forward, no acceleration feed-forward.

A scenario's servo truth (``servo:``, :class:`TargetTruth`) can sit between ``c`` and the set-point: ``c`` delayed
by ``d`` and passed through a first-order lag ``τ``, so the command-to-actual response differs from the model the
controller assumes by ``e^{−s d}/(1 + s τ)``.

Both accelerations of a tick depend only on the state at its start, so the plan computed for a reading (the
instant's q̈) is the one the next tick applies; it is cached until the state changes (:meth:`JointServo.invalidate`).
The joint-tracking stage is the kinematic arm's model of the joints; an arm model with its own joint dynamics uses
the set-point ``(q_s, q̇_s)`` and its own tracking instead.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

JOINT_ACCEL_MAX = 20.0
"""Joint acceleration bound of the servo set-point (rad/s²)."""
SERVO_ACCEL_MAX = 40.0
"""Joint acceleration bound of the joint servo tracking the set-point (rad/s²)."""


class TargetTruth:
    """The servo truth applied to the interpolated target ``c(t)``: ``u(t) = c(t − d)`` (linear between ticks),
    then ``τ ẏ = u − y``, integrated exactly for an input linear over each tick (first-order hold)::

        y⁺ = u⁺ + e (y − u) − (u⁺ − u)(τ/h)(1 − e),      e = exp(−h/τ)

    (on a ramp ``u = r t`` this is the steady ``y = u − r τ`` exactly). ``τ = 1/(2π f_b)``; ``f_b = None``: ``y = u``.

    Args:
        tick_s: the tick ``h`` (s).  delay_s: ``d`` (s, ≥ 0).  bandwidth_hz: ``f_b`` (Hz) or None.
        c0: the target it starts holding (rad).
    """

    def __init__(self, tick_s: float, delay_s: float, bandwidth_hz: float | None, c0: list[float]) -> None:
        steps = float(delay_s) / tick_s
        self._whole = int(math.floor(steps + 1e-9))
        self._frac = max(0.0, steps - self._whole)
        if self._frac < 1e-9:
            self._frac = 0.0
        self._tau_h = 0.0 if bandwidth_hz is None else 1.0 / (2.0 * math.pi * float(bandwidth_hz)) / tick_s
        self._e = math.exp(-1.0 / self._tau_h) if self._tau_h > 0.0 else 0.0
        self.reset(c0)

    def reset(self, c: list[float]) -> None:
        """At rest on ``c``: the delay line full of it, the lag settled on it."""
        self._history = [list(c) for _ in range(self._whole + 2)]  # newest last
        self._u = list(c)
        self.y = list(c)

    def advance(self, c: list[float]) -> list[float]:
        """The target ``c`` of the new instant in, the set-point's input ``y`` of that instant out."""
        hist = self._history
        hist.append(list(c))
        del hist[0]
        a, b = hist[-1 - self._whole], hist[-2 - self._whole]  # c(t − nh), c(t − (n+1)h)
        f = self._frac
        u_new = [x + f * (z - x) for x, z in zip(a, b)] if f else list(a)
        if self._tau_h > 0.0:
            e, k = self._e, self._tau_h * (1.0 - self._e)
            self.y = [u1 + e * (y0 - u0) - (u1 - u0) * k for u1, u0, y0 in zip(u_new, self._u, self.y)]
        else:
            self.y = u_new
        self._u = u_new
        return self.y


class JointServo:
    """Interpolated target, set-point filter and joint tracking of a servoL/servoJ stream.

    Args:
        tick_s: the controller tick (s).
        q0: the joints the servo starts from (rad).
        pos_min, pos_max, speed_max: joint limits (rad, rad/s): the plan checks the new joints against them.
        truth: the scenario's servo truth (extra delay s, bandwidth Hz) between the target and the set-point, or
            None (the servo as modelled).
    """

    def __init__(self, tick_s: float, q0: NDArray[np.float64], pos_min: Sequence[float], pos_max: Sequence[float],
                 speed_max: Sequence[float], truth: tuple[float, float | None] | None = None) -> None:
        self.tick_s = tick_s
        self._lo, self._hi, self._vmax = list(pos_min), list(pos_max), list(speed_max)
        self.q_cmd = q0.copy()  # the last streamed joint target
        self.q_cmd_prev = self.q_cmd
        # c(t), interpolated over each command's `time` from where it was when the command arrived (c0) to the new
        # target (c0 + cd): j ticks since then, fraction j·h/T.
        self.c = q0.tolist()
        self._truth = TargetTruth(tick_s, truth[0], truth[1], self.c) if truth is not None else None
        self.c_in = self._truth.y if self._truth is not None else self.c  # what the set-point follows
        self._c0 = self.c
        self._cd = [0.0] * 6
        self._c_j = 0
        self._c_rate = 1.0  # h/T: the fraction of the segment covered per tick
        self._c_moving = False
        self._plan: tuple[Any, ...] | None = None
        self.within = True  # the last servo tick ended inside the joint limits
        self.q_s = q0.tolist()  # the set-point (plain floats: only the servo loop and the published target read them)
        self.qd_s = [0.0] * 6
        self._omega = 2.0 / 0.05
        self._kp = 500.0
        self._kd = 2.0 * math.sqrt(500.0)
        self.args: tuple[float, float] = (0.05, 500.0)

    def set_params(self, lookahead: float, gain: float) -> None:
        """``ω = 2/lookahead``, ``K_p = gain`` (1/s²), ``K_d = 2√K_p`` (1/s); clamped to ur_rtde's ranges
        (lookahead 0.03–0.2 s, gain 100–2000)."""
        self.args = (lookahead, gain)
        la = min(max(float(lookahead), 0.03), 0.2)
        kp = min(max(float(gain), 100.0), 2000.0)
        self._omega = 2.0 / la
        self._kp = kp
        self._kd = 2.0 * math.sqrt(kp)
        self._plan = None

    def start(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> None:
        """A new stream starts its set-point and its interpolated target at the actual joints."""
        self.q_s = q.tolist()
        self.qd_s = qd.tolist()
        self.c = q.tolist()
        self._reset_truth()
        self._plan = None

    def _reset_truth(self) -> None:
        if self._truth is not None:
            self._truth.reset(self.c)
            self.c_in = self._truth.y
        else:
            self.c_in = self.c

    def hold(self, q: NDArray[np.float64]) -> None:
        """Target the joints ``q`` (after a protective stop is cleared)."""
        self.q_cmd = q.copy()
        self.c = q.tolist()
        self._reset_truth()

    def start_segment(self, q_c: NDArray[np.float64], duration: float) -> None:
        """Interpolate the target from where it is now to ``q_c`` over ``duration`` s (at least one tick), then hold.
        ``c(t)`` is continuous: a command does not change the target of the current instant, so the instant's
        accelerations (and readings) do not depend on whether or when the next command arrives."""
        self._c_j = 0
        self._c_moving = True
        d = float(duration) if math.isfinite(float(duration)) else 0.0
        self._c_rate = self.tick_s / d if d > self.tick_s else 1.0
        if self._c_rate < 1.0:  # (a one-tick segment only needs its end, self.q_cmd)
            c0 = self.c
            self._c0 = c0
            self._cd = [x - c for x, c in zip(q_c.tolist(), c0)]

    def invalidate(self) -> None:
        """The joints changed: the next plan starts from the new state."""
        self._plan = None

    def plan(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> tuple[Any, ...]:
        """The next tick from the state of this instant: ``(q_s⁺, q̇_s⁺, q⁺, q̇⁺, q̈, within)`` per joint (lists),
        ``q̈`` the tick's constant joint acceleration, ``within`` whether the new joints are inside the position
        and speed limits (the tick's limit check, done here)."""
        plan = self._plan
        if plan is not None:
            return plan
        h = self.tick_s
        w = self._omega
        w2, w2x, hh = w * w, 2.0 * w, 0.5 * h * h
        kp, kd = self._kp, self._kd
        amax, smax = JOINT_ACCEL_MAX, SERVO_ACCEL_MAX
        qs_out, qds_out, q_out, qd_out, b_out = [], [], [], [], []
        within = True
        for c, s, sd, x, xd, lo, hi, vmax in zip(self.c_in, self.q_s, self.qd_s, q.tolist(), qd.tolist(),
                                                 self._lo, self._hi, self._vmax):
            a = w2 * (c - s) - w2x * sd
            a = amax if a > amax else (-amax if a < -amax else a)
            s += h * sd + hh * a
            sd += h * a
            b = kp * (s - x) + kd * (sd - xd)
            b = smax if b > smax else (-smax if b < -smax else b)
            x += h * xd + hh * b  # exact for the tick's constant q̈
            xd += h * b
            if x < lo or x > hi or xd > vmax or xd < -vmax:
                within = False
            qs_out.append(s)
            qds_out.append(sd)
            q_out.append(x)
            qd_out.append(xd)
            b_out.append(b)
        plan = (qs_out, qds_out, q_out, qd_out, b_out, within)
        self._plan = plan
        return plan

    def step(self, q: NDArray[np.float64], qd: NDArray[np.float64]
             ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """One tick of the plan: the new ``(q, q̇, q̈)``; then the interpolated target moves on by one tick."""
        qs, qds, q_out, qd_out, bs, self.within = self.plan(q, qd)
        self.q_s, self.qd_s = qs, qds
        if self._c_moving:  # then the segment's end is held until the next command
            j = self._c_j + 1
            self._c_j = j
            f = j * self._c_rate
            if f >= 1.0 - 1e-9:
                self.c = self.q_cmd.tolist()  # exactly the target at the segment's end
                self._c_moving = False
            else:
                self.c = [c + f * d for c, d in zip(self._c0, self._cd)]
        if self._truth is not None:
            self.c_in = self._truth.advance(self.c)
        else:
            self.c_in = self.c
        return np.array(q_out), np.array(qd_out), np.array(bs)
