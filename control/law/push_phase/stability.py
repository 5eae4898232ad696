"""Stability of the push phase's feedback: the linear loop per channel, its poles, and the check that refuses
settings outside the stable region. Pure math, no I/O (docs/how-it-works/push-phase.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from control.config import ControllerParams, ServoResponse
from control.law.push_phase.settings import CompensationSettings, CompensationSettingsError
from control.payload import InertialParams

DEFAULT_SAFETY_FACTOR = 1.3
"""Settings are accepted when the loop is still stable with the compensation this much stronger (a 30 % mass
over-estimate, or a gain of 1.3). The linear loop puts the edge for a 25 % over-estimate at r = 0.24 (Table 1,
125 Hz), the simulator between 0.25 and 0.3 (``benchmarks/push_phase.py``): the check asks for 30 %, edge 0.29."""

RADIUS_TOLERANCE = 1e-9
"""A loop is accepted when its spectral radius is below 1 by at least this much (or, when the paper's own loop has a
pole on the unit circle — no damping and no decay, a truly free body — not above 1 by more)."""


@dataclass(frozen=True)
class ServoModel:
    """Linear model of servoL tracking per Cartesian axis: the simulator's two-stage follower (docs/how-it-works/simulator.md).

    A set-point ``ẍ_s = ω_s² (x_c − x_s) − 2 ω_s ẋ_s`` (``ω_s = 2/lookahead``) follows the streamed target ``x_c``;
    the joints follow the set-point, ``ẍ = K_p (x_s − x) + K_d (ẋ_s − ẋ)`` (``K_p = gain``, ``K_d = 2√K_p``). The target
    moves to each new pose at constant speed over the period (``hold=False``: servoL's ``time``, and the simulator
    since it interpolates) or jumps to it and is held (``hold=True``: the simulator's first versions, whose robot then
    jerked within every 8 ms period), ``command_delay_s`` after the sample (one 2 ms tick). The robot's acceleration
    seen by the sensor is ``ẍ``.
    """

    omega_n: float  # rad/s, set-point filter
    kp: float = 500.0  # 1/s²
    kd: float = 2.0 * math.sqrt(500.0)  # 1/s
    command_delay_s: float = 0.002
    hold: bool = False
    extra_delay_s: float = 0.0  # s, a measured servo's extra delay of the target (control characterize)
    lag_time_constant_s: float = 0.0  # s, and its first-order lag: the set-point follows the target through it
    source: str = "assumed"  # "assumed" (the model above) or "measured" (with a configured servo_response)

    @classmethod
    def from_params(cls, params: ControllerParams, command_delay_s: float = 0.002, hold: bool = False,
                    measured: "ServoResponse | None" = None) -> "ServoModel":
        """The servo of ``params`` (lookahead, gain); with ``measured`` (a robot config's ``servo_response``) its
        extra delay and lag too (negative delays, within the fit's σ of 0, count as 0)."""
        gain = float(params.servo_gain)
        if measured is None:
            return cls(2.0 / params.servo_lookahead, gain, 2.0 * math.sqrt(gain), command_delay_s, hold)
        return cls(2.0 / params.servo_lookahead, gain, 2.0 * math.sqrt(gain), command_delay_s, hold,
                   max(0.0, float(measured.extra_delay_s)), max(0.0, float(measured.lag_time_constant_s)), "measured")

    def describe(self) -> str:
        """Which servo the check used, for messages."""
        base = f"lookahead {2.0 / self.omega_n:g} s, gain {self.kp:g}"
        if self.source == "measured":
            return (f"measured servo response ({base}, + {self.extra_delay_s * 1e3:.1f} ms delay, lag "
                    f"{self.lag_time_constant_s * 1e3:.1f} ms)")
        return f"assumed servo model ({base}, no extra delay or lag)"

    @property
    def lag_s(self) -> float:
        """Tracking lag of a ramp (s): the set-point's ``2/ω_s`` plus the joints' ``K_d/K_p − 2/√K_p·…`` (≈ 0)."""
        return 2.0 / self.omega_n


@dataclass(frozen=True)
class LoopChannel:
    """One scalar channel of the push-phase loop (module docstring of :func:`closed_loop_matrix`).

    Translation: ``virtual = m_v`` (kg), ``physical = m_p``, ``estimate = m̂``, ``damping = b_t``.
    Rotation about a principal axis: the inertias (kg·m²) about the CoM, ``damping = 0``.
    """

    virtual: float
    physical: float
    estimate: float
    damping: float
    decay: float  # λ per step
    ema_alpha: float  # α per step
    name: str = ""


def _command_delay(servo: ServoModel, dt: float) -> tuple[int, float]:
    """The target's delay after the sample as whole periods (the model's speeds queued) and the rest (s, < dt)."""
    total = max(servo.command_delay_s, 0.0) + servo.extra_delay_s
    whole = int(math.floor(total / dt + 1e-9))
    return whole, min(max(total - whole * dt, 0.0), dt)


def _layout(settings: CompensationSettings, servo: ServoModel | None = None, dt: float = 1.0) -> dict[str, int]:
    d = settings.extra_delay_steps
    queued = _command_delay(servo, dt)[0] if servo is not None else 0
    lag = ["e"] if servo is not None and servo.lag_time_constant_s > 0.0 else []
    names = (["F", "v"] + [f"vh{i}" for i in range(d + 1)] + ["p", "vs", "q", "vr"] + lag
             + [f"vrh{i}" for i in range(d + 1)] + ["ahat", "araw"] + [f"vq{i}" for i in range(queued + 1 if queued else 0)])
    return {n: i for i, n in enumerate(names)}


def _servo_maps(servo: ServoModel, dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exact transition maps of ``[p = y − x_s, v_s, q = x_s − x, v_r, (e = x_c − y), u]`` over the command delay's
    rest and the rest of the period; ``u`` is the target's speed (used only for a ramped target; a held one jumps
    between the maps); ``y`` the target the set-point sees: ``x_c`` itself, or through a measured servo's lag,
    ``τ ẏ = x_c − y`` (then ``ė = u − e/τ``, ``ṗ = e/τ − v_s``)."""
    w, kp, kd = servo.omega_n, servo.kp, servo.kd
    ramp = 0.0 if servo.hold else 1.0
    tau = servo.lag_time_constant_s
    if tau > 0.0:
        a = np.array([[0.0, -1.0, 0.0, 0.0, 1.0 / tau, 0.0],
                      [w * w, -2.0 * w, 0.0, 0.0, 0.0, 0.0],
                      [0.0, 1.0, 0.0, -1.0, 0.0, 0.0],
                      [0.0, kd, kp, -kd, 0.0, 0.0],
                      [0.0, 0.0, 0.0, 0.0, -1.0 / tau, ramp],
                      [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    else:
        a = np.array([[0.0, -1.0, 0.0, 0.0, ramp],
                      [w * w, -2.0 * w, 0.0, 0.0, 0.0],
                      [0.0, 1.0, 0.0, -1.0, 0.0],
                      [0.0, kd, kp, -kd, 0.0],
                      [0.0, 0.0, 0.0, 0.0, 0.0]])
    h = _command_delay(servo, dt)[1]
    return expm(a * h), expm(a * (dt - h))


def loop_step(x: NDArray[np.float64], f_ext: float, channel: LoopChannel, settings: CompensationSettings,
              servo: ServoModel, dt: float, maps: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
              layout: dict[str, int] | None = None) -> NDArray[np.float64]:
    """One control step of the linearised push-phase loop of one channel (contact confirmed, β = 1, no caps).

    With the servo's states (:class:`ServoModel`: set-point error ``p = x_c − x_s``, set-point speed ``v_s``,
    joint error ``q = x_s − x``, robot velocity ``v_r``)::

        a_r   = K_p q + K_d (v_s − v_r)                        robot acceleration seen by the sensor
        â     = (v_{k−d} − v_{k−d−1})/dt (commanded)  or  (v_r,k−d − v_r,k−d−1)/dt (measured, then the lead L
                and the EMA β: â ← â + L (â − â_prev))
        F_c   = F_ext − m_p a_r + g m̂ â                    compensated reading
        F_f   = α F_c + (1 − α) F_f                          Eq. 9
        v⁺    = λ (v (1 − b dt/m_v) + dt F_f / m_v)          Eqs. 10–11
        servo: the two stages integrated exactly over the period; the new target takes over h after the
               sample, held (p += v⁺ dt) or ramping at v⁺ (ServoModel.hold)

    ``g`` = 0 is the paper's loop. Linear in ``(x, F_ext)``.
    """
    lay = layout or _layout(settings, servo, dt)
    phi1, phi2 = maps or _servo_maps(servo, dt)
    d = settings.extra_delay_steps
    y = x.copy()
    p, vs, q, vr = x[lay["p"]], x[lay["vs"]], x[lay["q"]], x[lay["vr"]]
    a_r = servo.kp * q + servo.kd * (vs - vr)
    if settings.source == "commanded":
        hist = [x[lay["v"]]] + [x[lay[f"vh{i}"]] for i in range(d + 1)]
    else:
        hist = [vr] + [x[lay[f"vrh{i}"]] for i in range(d + 1)]
    a_raw = (hist[d] - hist[d + 1]) / dt
    a_est = a_raw
    if settings.source == "measured" and settings.measured_lead:
        a_est = a_raw + settings.measured_lead * (a_raw - x[lay["araw"]])
    b = settings.accel_filter_alpha if settings.source == "measured" else 1.0
    ahat = b * a_est + (1.0 - b) * x[lay["ahat"]]
    f_c = f_ext - channel.physical * a_r + settings.gain * channel.estimate * ahat
    f_f = channel.ema_alpha * f_c + (1.0 - channel.ema_alpha) * x[lay["F"]]
    v = x[lay["v"]]
    v_next = channel.decay * (v * (1.0 - channel.damping * dt / channel.virtual) + dt * f_f / channel.virtual)
    # The speed that takes over the target this period: the model's new one, or (a measured servo's whole periods
    # of extra delay) the one queued that many periods ago.
    # Queue vq0..vq_n = v_k … v_{k−n}: the speed taking over is v_{k+1−n}, the one before it v_{k−n}.
    queued = _command_delay(servo, dt)[0]
    v_cmd = x[lay[f"vq{queued - 1}"]] if queued else v_next
    v_prev = x[lay[f"vq{queued}"]] if queued else v
    lagged = "e" in lay
    state = [p, vs, q, vr] + ([x[lay["e"]]] if lagged else []) + [v_prev]
    z = phi1 @ np.array(state)  # until the new target takes over: the previous one (ramping at its speed)
    if servo.hold:
        z[4 if lagged else 0] += v_cmd * dt  # the held target jumps by one step of the model
    z[-1] = v_cmd
    z = phi2 @ z
    y[lay["F"]] = f_f
    y[lay["v"]] = v_next
    for i in range(d, 0, -1):
        y[lay[f"vh{i}"]] = x[lay[f"vh{i - 1}"]]
        y[lay[f"vrh{i}"]] = x[lay[f"vrh{i - 1}"]]
    y[lay["vh0"]] = v
    y[lay["vrh0"]] = vr
    y[lay["p"]], y[lay["vs"]], y[lay["q"]], y[lay["vr"]] = z[0], z[1], z[2], z[3]
    if lagged:
        y[lay["e"]] = z[4]
    for i in range(queued, 0, -1):
        y[lay[f"vq{i}"]] = x[lay[f"vq{i - 1}"]]
    if queued:
        y[lay["vq0"]] = v_next
    y[lay["ahat"]] = ahat
    y[lay["araw"]] = a_raw
    return y


def closed_loop_matrix(channel: LoopChannel, settings: CompensationSettings, servo: ServoModel,
                       dt: float) -> NDArray[np.float64]:
    """State-transition matrix ``A`` of :func:`loop_step` (``x⁺ = A x`` with ``F_ext = 0``), column by column."""
    lay = _layout(settings, servo, dt)
    maps = _servo_maps(servo, dt)
    n = len(lay)
    a = np.empty((n, n))
    for i in range(n):
        x = np.zeros(n)
        x[i] = 1.0
        a[:, i] = loop_step(x, 0.0, channel, settings, servo, dt, maps, lay)
    return a


def spectral_radius(channel: LoopChannel, settings: CompensationSettings, servo: ServoModel, dt: float) -> float:
    """Largest closed-loop pole magnitude ``max |z_i|`` (< 1: stable)."""
    return float(np.max(np.abs(np.linalg.eigvals(closed_loop_matrix(channel, settings, servo, dt)))))


def simulate_loop(channel: LoopChannel, settings: CompensationSettings, servo: ServoModel, dt: float,
                  f_ext: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Run the linear loop on a force sequence: model velocity ``v`` and robot velocity ``v_r`` per step."""
    lay = _layout(settings, servo, dt)
    maps = _servo_maps(servo, dt)
    x = np.zeros(len(lay))
    f = np.asarray(f_ext, dtype=float)
    v, vr = np.empty(len(f)), np.empty(len(f))
    for k, fk in enumerate(f):
        x = loop_step(x, float(fk), channel, settings, servo, dt, maps, lay)
        v[k], vr[k] = x[lay["v"]], x[lay["vr"]]
    return v, vr


# ---------------------------------------------------------------------------------------- the region


def _ema_alphas(params: ControllerParams, alpha0: float, settings: CompensationSettings, torque: bool = False) -> list[float]:
    """The EMA coefficients the pipeline can run with: Eq. 9's two, or the improved mode's fixed one."""
    gain = settings.contact_ema_gain
    if torque and settings.torque_ema_gain is not None and gain is not None:
        gain = settings.torque_ema_gain
    gains = [params.ema_low_speed_gain, params.ema_high_speed_gain] if gain is None else [gain]
    return sorted({min(1.0, alpha0 * g) for g in gains})


def loop_channels(params: ControllerParams, virtual: InertialParams, physical: InertialParams | None = None,
                  settings: CompensationSettings | None = None,
                  estimate: InertialParams | None = None) -> list[LoopChannel]:
    """The channels a config gives: translation, and rotation about each principal axis of the virtual inertia,
    each at every EMA coefficient the pipeline can use (low speed, high speed, contact)."""
    settings = settings or CompensationSettings()
    physical = physical or virtual
    estimate = estimate or physical
    out = []
    for alpha in _ema_alphas(params, params.force_ema_alpha, settings):
        out.append(LoopChannel(virtual.mass, physical.mass, estimate.mass, params.translational_damping,
                               params.translational_decay, alpha, f"translation α={alpha:.4g}"))
    moments, axes = np.linalg.eigh(virtual.inertia)
    for i in range(3):
        u = axes[:, i]
        ip, ie = float(u @ physical.inertia @ u), float(u @ estimate.inertia @ u)
        for alpha in _ema_alphas(params, params.torque_ema_alpha, settings, torque=True):
            out.append(LoopChannel(float(moments[i]), ip, ie, 0.0, params.rotational_decay, alpha,
                                   f"rotation axis {i + 1} (I_v={moments[i]:.3f}) α={alpha:.4g}"))
    return out


@dataclass(frozen=True)
class StabilityReport:
    """Spectral radius per channel: the paper's loop, at the settings, and at ``safety_factor`` times the gain."""

    radii: dict[str, float]
    radii_safety: dict[str, float]
    radii_paper: dict[str, float]
    safety_factor: float

    def limit(self, name: str) -> float:
        """Largest accepted radius of a channel: below 1 by :data:`RADIUS_TOLERANCE`; on the unit circle only when
        the paper's own loop has its pole there too (no damping and no decay: a truly free body)."""
        paper = self.radii_paper[name]
        return 1.0 + RADIUS_TOLERANCE if abs(paper - 1.0) <= RADIUS_TOLERANCE else 1.0 - RADIUS_TOLERANCE

    @property
    def margins(self) -> dict[str, float]:
        """``limit − radius`` per channel (the worse of the settings and the stronger gain); < 0 = outside."""
        return {k: self.limit(k) - max(self.radii[k], self.radii_safety[k]) for k in self.radii}

    @property
    def worst(self) -> float:
        return max(list(self.radii.values()) + list(self.radii_safety.values()))

    @property
    def stable(self) -> bool:
        return min(self.margins.values()) > 0.0


def default_servos(params: ControllerParams) -> tuple[ServoModel, ...]:
    """The servo model the region is drawn for: the target ramped over the period (servoL's ``time``, as the
    simulator does). :class:`ServoModel` with ``hold=True`` is a target applied at once and held
    (``docs/how-it-works/push-phase.md``, stability)."""
    return (ServoModel.from_params(params, hold=False),)


def stability_report(params: ControllerParams, virtual: InertialParams, physical: InertialParams | None = None,
                     settings: CompensationSettings | None = None,
                     servo: ServoModel | Sequence[ServoModel] | None = None,
                     safety_factor: float = DEFAULT_SAFETY_FACTOR) -> StabilityReport:
    """Closed-loop spectral radii of every channel (:func:`loop_channels`) under each servo model
    (:func:`default_servos` unless given): at the settings, at ``safety_factor`` times the gain, and with no
    compensation (the paper's loop, the reference for :meth:`StabilityReport.limit`)."""
    settings = settings or CompensationSettings.from_params(params)
    servos = default_servos(params) if servo is None else ((servo,) if isinstance(servo, ServoModel) else tuple(servo))
    dt = params.dt
    radii, radii_s, radii_p = {}, {}, {}
    strong = replace(settings, gain=min(2.0, settings.gain * safety_factor))
    paper = replace(settings, gain=0.0)
    for sv in servos:
        tag = f", {'held' if sv.hold else 'ramped'} target" if len(servos) > 1 else ""
        for ch in loop_channels(params, virtual, physical, settings):
            name = ch.name + tag
            radii[name] = spectral_radius(ch, settings, sv, dt)
            radii_s[name] = spectral_radius(ch, strong, sv, dt)
            radii_p[name] = spectral_radius(ch, paper, sv, dt)
    return StabilityReport(radii, radii_s, radii_p, safety_factor)


def check_compensation_settings(params: ControllerParams, virtual: InertialParams,
                                physical: InertialParams | None = None,
                                settings: CompensationSettings | None = None,
                                servo: ServoModel | Sequence[ServoModel] | None = None,
                                safety_factor: float = DEFAULT_SAFETY_FACTOR,
                                where: str = "controller") -> StabilityReport:
    """Refuse compensation settings outside the stability region; return the report when inside.

    Inside means: every channel's closed loop (translation; rotation about each principal axis; each EMA
    coefficient in use) has all poles strictly inside the unit circle (:meth:`StabilityReport.limit`) both at the
    settings and with the compensation ``safety_factor`` times stronger, under the servo model(s) of
    :func:`default_servos`.

    Raises:
        CompensationSettingsError: naming the worst channel, its pole radius, and what to change.
    """
    settings = settings or CompensationSettings.from_params(params)
    report = stability_report(params, virtual, physical, settings, servo, safety_factor)
    if not report.stable:
        name = min(report.margins.items(), key=lambda kv: kv[1])[0]
        radius = max(report.radii[name], report.radii_safety[name])
        ratio = virtual.mass / (physical or virtual).mass
        raise CompensationSettingsError(
            where, "compensation_gain",
            f"inertial compensation (gain {settings.gain:g}, source {settings.source}, delay "
            f"{settings.extra_delay_steps} step(s), {params.rate_hz:g} Hz, virtual/physical mass {ratio:.3g}) is "
            f"outside the stability region: {name} has a closed-loop pole at |z| = {radius:.6f} "
            f"(limit {report.limit(name):.6f}, checked up to gain ×{safety_factor:g})",
            "lower compensation_gain, make the virtual body heavier relative to the mock-up, or take the motion "
            "with less lag (no extra delay, less acceleration filtering) (docs/how-it-works/push-phase.md, stability)")
    return report


def min_stable_ratio(params: ControllerParams, physical: InertialParams, settings: CompensationSettings,
                     servo: ServoModel | Sequence[ServoModel] | None = None,
                     safety_factor: float = DEFAULT_SAFETY_FACTOR, lo: float = 0.02, hi: float = 20.0,
                     iterations: int = 12, grid: int = 16) -> float:
    """Edge of the region in the virtual/physical ratio ``r`` (mass and inertia scaled together).

    Scans ``r`` from ``hi`` down a geometric grid to the first setting outside the region, then bisects between it
    and the last one inside. Returns ``lo`` when the whole grid is inside and ``inf`` when ``hi`` is not.
    """

    def ok(r: float) -> bool:
        virtual = InertialParams(physical.mass * r, physical.com, physical.inertia * r)
        return stability_report(params, virtual, physical, settings, servo, safety_factor).stable

    if not ok(hi):
        return math.inf
    ratios = np.geomspace(hi, lo, grid)
    inside = hi
    for r in ratios[1:]:
        if not ok(float(r)):
            bad = float(r)
            break
        inside = float(r)
    else:
        return lo
    for _ in range(iterations):
        mid = math.sqrt(bad * inside)
        if ok(mid):
            inside = mid
        else:
            bad = mid
    return inside


# ------------------------------------------------------------------------------------ the contact mode's margin
CONTACT_RATIOS = np.linspace(0.05, 4.0, 80)  # K/K̂ scanned for the contact mode's margin


def contact_loop_radius(mass: float, k_hat: float, d_hat: float, ratio: float, delay_s: float, dt: float) -> float:
    """Spectral radius of the contact mode's loop along the normal (:mod:`control.law.contact_mode`) with a true
    contact ``K = ratio·K̂``, ``D = ratio·D̂``: the emulated body ``v⁺ = v + (dt/m) F``, ``x⁺ = x + dt v⁺`` under

        F_k = −K̂ x_k − D̂ v_k − (K − K̂) x_{k−N} − (D − D̂) v_{k−N},

    the arm being the emulated body ``N = round(delay_s/dt)`` periods late (the servo as a pure delay: its lag to a
    ramp, ``lookahead`` plus the command and any extra delay)."""
    n = max(0, int(round(delay_s / dt)))
    size = 2 * (n + 1)  # [x_k, v_k, x_{k−1}, v_{k−1}, …, x_{k−N}, v_{k−N}]
    a = np.zeros((size, size))
    dk, dd = (ratio - 1.0) * k_hat, (ratio - 1.0) * d_hat
    g = dt / mass
    row_v = np.zeros(size)
    row_v[0], row_v[1] = -g * k_hat, 1.0 - g * d_hat
    row_v[2 * n] += -g * dk
    row_v[2 * n + 1] += -g * dd
    a[1] = row_v
    a[0] = dt * row_v
    a[0, 0] += 1.0
    for i in range(1, n + 1):  # shift the history
        a[2 * i, 2 * (i - 1)] = 1.0
        a[2 * i + 1, 2 * (i - 1) + 1] = 1.0
    return float(np.max(np.abs(np.linalg.eigvals(a))))


def contact_margin(params: ControllerParams, mass: float, servo: ServoModel | None = None) -> tuple[float, float]:
    """The range ``(r_lo, r_hi)`` of ``K/K̂`` (true over configured contact stiffness, damping in proportion) over
    which the contact mode's loop (:func:`contact_loop_radius`) is stable at the servo's delay (``servo`` default:
    the assumed model of ``params``); ``(nan, nan)`` when even the exact contact is not (a contact too stiff for the
    rate: ``√(K̂/m)·dt`` near 2)."""
    sv = servo or ServoModel.from_params(params)
    delay = 2.0 / sv.omega_n + sv.command_delay_s + sv.extra_delay_s + sv.lag_time_constant_s
    k_hat, d_hat = float(params.contact_stiffness), float(params.contact_damping)
    stable = [contact_loop_radius(mass, k_hat, d_hat, r, delay, params.dt) <= 1.0 + RADIUS_TOLERANCE
              for r in CONTACT_RATIOS]
    i = int(np.argmin(np.abs(CONTACT_RATIOS - 1.0)))
    if not stable[i]:
        return math.nan, math.nan
    lo = hi = i
    while lo > 0 and stable[lo - 1]:
        lo -= 1
    while hi < len(stable) - 1 and stable[hi + 1]:
        hi += 1
    return float(CONTACT_RATIOS[lo]), float(CONTACT_RATIOS[hi])


def check_contact_margin(params: ControllerParams, mass: float, servo: ServoModel | None = None,
                         where: str = "(controller)") -> tuple[float, float]:
    """The contact mode's gate: :func:`contact_margin` at ``servo`` (a robot config's measured ``servo_response``
    through :meth:`ServoModel.from_params`, else the assumed model of ``params``), refused with
    :class:`CompensationSettingsError` when even the exact contact is unstable at the rate (``√(K̂/m)·dt`` near 2:
    no servo can help, so the refusal does not depend on it; the margin does)."""
    margin = contact_margin(params, mass, servo)
    if math.isnan(margin[0]):
        raise CompensationSettingsError(
            where, "contact_stiffness",
            f"a contact of {params.contact_stiffness:g} N/m on {mass:g} kg is unstable at {params.rate_hz:g} Hz "
            "(√(K/m)·dt ≥ 2)", "run at 500 Hz or give a softer contact_stiffness")
    return margin
