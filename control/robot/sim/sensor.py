"""The simulated wrist F/T sensor and the controller's payload compensation: what turns the true flange wrench into
``ft_raw_wrench`` and ``actual_TCP_force``. Pure computation, no I/O.

The arm motion model supplies the true wrench the ideal sensor would read (world axes, torque about the TCP) and
the flange rotation ``R``; this model adds its errors. With ``B = blockdiag(R, R)`` and ``{T}`` the sensor frame::

    raw   = true − k_drag·[v, 0] + B·(bias_T + drift_T(t) + noise_T + spike_T − offset_T)
    force = raw − gravity_wrench(configured mass, configured CoM, R)          (actual_TCP_force)

* noise: white, σ per axis (``force_noise_std`` N, ``torque_noise_std`` N·m), drawn every tick;
* drift: a random walk of ``drift_std·√h`` per tick of length ``h`` (N/√s, N·m/√s);
* spikes: at ``spike_rate_hz``, size ``spike_force`` / ``spike_torque`` in independent random directions;
* the measured artefacts (coloured noise, resonance bursts, warm-up, steps, crosstalk, gravity offset,
  quantisation, raw offset) when the scenario has any: :class:`control.robot.sim.sensor_artefacts.SensorArtefacts`
  adds its error to the ``{T}`` terms above and may reshape the reading;
* ``offset_T``: chosen by :meth:`FTSensor.zero` (``zero_ft_sensor``, ``set_payload``) so that the noise-free
  ``actual_TCP_force`` reads zero at that instant.

Every tick draws its random numbers (:meth:`FTSensor.draw`) whether or not its reading is computed, so a run is
the same however often it is read. Random numbers come in blocks of ``_NOISE_BLOCK`` ticks: one RNG call per
4 s of simulated time, not one per tick.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from control.config import SensorModel
from control.payload import gravity_wrench
from control.robot.sim.sensor_artefacts import SensorArtefacts, quantise, unit_pair
from trajectories.frames import GRAVITY

_GRAVITY_DIR = np.asarray(GRAVITY, dtype=float) / float(np.linalg.norm(GRAVITY))

_NOISE_BLOCK = 2048  # ticks of pre-drawn random numbers


class FTSensor:
    """Sensor errors (bias, drift, noise, spikes, zero offset) and the configured-payload compensation.

    Args:
        model: the scenario's sensor model.
        tick_s: the controller tick (s): sets the drift step and the per-tick spike probability.
        rng_noise, rng_spike: independent streams for noise/drift and for spikes.
        artefacts: the measured artefacts, with their own stream (None: none in the scenario).
    """

    def __init__(self, model: SensorModel, tick_s: float, rng_noise: np.random.Generator,
                 rng_spike: np.random.Generator, artefacts: SensorArtefacts | None = None) -> None:
        self._artefacts = artefacts
        self._noise_std = np.array([model.force_noise_std] * 3 + [model.torque_noise_std] * 3)
        self._drift_step = np.array([model.drift_std[0]] * 3 + [model.drift_std[1]] * 3) * math.sqrt(tick_s)
        self._spike_p = 1.0 - math.exp(-model.spike_rate_hz * tick_s)
        self._drag = float(model.velocity_drag)
        self._bias_t = np.asarray(model.bias, dtype=float).copy()
        self._rng_noise = rng_noise
        self._rng_spike = rng_spike
        self._noise_block = np.empty((0, 12))
        self._noise_index = 0
        self._spike_block = np.empty(0)
        self._spike_u = 1.0
        self.spike_sizes = np.array([model.spike_force] * 3 + [model.spike_torque] * 3)
        self._drift_t = np.zeros(6)
        self._offset_t = np.zeros(6)
        self._sensor_const = self._bias_t - self._offset_t  # bias_T − offset_T, refreshed on every zeroing
        self._tick_noise = np.zeros(6)  # this tick's noise σ·n in {T}
        self._tick_spike: NDArray[np.float64] | None = None
        # Controller-side payload (setPayload / setTargetPayload): what actual_TCP_force compensates.
        self.cfg_mass = 0.0
        self.cfg_cog = np.zeros(3)
        self.cfg_inertia = np.zeros(3)

    # ---- per tick
    def _next_random(self) -> NDArray[np.float64]:
        """This tick's 12 scaled normals (6 noise ``σ·n``, 6 drift increments ``σ_d·√h·n``) and one uniform for
        spikes."""
        if self._noise_index >= len(self._noise_block):
            block = self._rng_noise.standard_normal((_NOISE_BLOCK, 12))
            block[:, :6] *= self._noise_std
            block[:, 6:] *= self._drift_step
            self._noise_block = block
            self._spike_block = self._rng_spike.random(_NOISE_BLOCK)
            self._noise_index = 0
        i = self._noise_index
        self._noise_index = i + 1
        self._spike_u = float(self._spike_block[i])
        return self._noise_block[i]

    def draw(self, t: float, burst: NDArray[np.float64] | None = None) -> None:
        """This tick's random terms at time ``t`` (s): drift step, noise (through the artefacts' noise model when
        there is one), a spike at the scenario's rate, plus ``burst`` (a fault's spike in {T}, N and N·m)."""
        rnd = self._next_random()
        self._drift_t += rnd[6:]
        self._tick_noise = rnd[:6] if self._artefacts is None else self._artefacts.advance(t, rnd[:6])
        spike = None
        if self._spike_u < self._spike_p:
            spike = self.spike_sizes * unit_pair(self._rng_spike)
        if burst is not None:
            spike = burst if spike is None else spike + burst
        self._tick_spike = spike

    def read(self, true_wrench: NDArray[np.float64], rot: NDArray[np.float64], linear_velocity: NDArray[np.float64],
             joint_speed: NDArray[np.float64], first: bool = False,
             joint_position: NDArray[np.float64] | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(ft_raw_wrench, actual_TCP_force)`` of this tick (N, N·m; world axes, about the TCP) from the true
        flange wrench, the flange rotation ``R``, its linear velocity (m/s, for the drag artefact) and the joint
        speed (rad/s, for the crosstalk artefact). ``first``: the reading before any tick (no noise drawn yet).
        ``joint_position`` (rad): for the ripple artefact (None: none)."""
        phys = self._with_drag(true_wrench, linear_velocity)
        if first:
            sensor_t = self._bias_t + self._drift_t - self._offset_t
        else:
            sensor_t = self._sensor_const + self._drift_t + self._tick_noise
            if self._tick_spike is not None:
                sensor_t += self._tick_spike
        art = self._artefacts
        if art is not None:
            sensor_t = sensor_t + art.error(joint_speed, rot.T @ _GRAVITY_DIR, q=joint_position)
        # B·s with B = blockdiag(R, R): rotate the force and torque halves in one product.
        raw = phys + (rot @ sensor_t.reshape(2, 3).T).T.reshape(6)
        zeroed = raw
        if art is not None and art.params.reshapes_reading:
            raw, zeroed = self._reshape_reading(raw, rot)
        if self.cfg_mass != 0.0:
            force = zeroed - gravity_wrench(self.cfg_mass, self.cfg_cog, rot, GRAVITY)
        else:
            force = zeroed.copy()
        return raw, force

    def _reshape_reading(self, zeroed: NDArray[np.float64], rot: NDArray[np.float64]
                         ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(ft_raw_wrench, zeroed reading)`` (world axes) from the zeroed reading: in ``{T}`` the sensor's own
        value is the zeroed one plus ``offset_T + raw_offset`` when ``raw_offset`` is set (``ft_raw_wrench`` is not
        zeroed); that value is quantised, and the zeroed reading is the quantised one minus the same offsets."""
        assert self._artefacts is not None
        p = self._artefacts.params
        own_t = np.concatenate([rot.T @ zeroed[:3], rot.T @ zeroed[3:]])
        shift = None if p.raw_offset is None else self._offset_t + p.raw_offset
        if shift is not None:
            own_t += shift
        own_t = quantise(own_t, p.resolution)
        raw = np.concatenate([rot @ own_t[:3], rot @ own_t[3:]])
        if shift is None:
            return raw, raw
        zero_t = own_t - shift
        return raw, np.concatenate([rot @ zero_t[:3], rot @ zero_t[3:]])

    def _with_drag(self, true_wrench: NDArray[np.float64], linear_velocity: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._drag > 0.0:
            true_wrench = true_wrench.copy()
            true_wrench[:3] -= self._drag * linear_velocity
        return true_wrench

    # ---- commands
    def set_payload(self, mass: float, cog: ArrayLike, inertia: ArrayLike | None = None) -> None:
        """The payload ``actual_TCP_force`` compensates (kg, m in {T}; inertia stored, only gravity compensated)."""
        self.cfg_mass = float(mass)
        self.cfg_cog = np.array(cog, dtype=float).reshape(3)
        if inertia is not None:
            self.cfg_inertia = np.array(inertia, dtype=float)

    def zero(self, true_wrench: NDArray[np.float64], rot: NDArray[np.float64],
             linear_velocity: NDArray[np.float64], joint_speed: NDArray[np.float64],
             joint_position: NDArray[np.float64] | None = None) -> None:
        """``offset_T`` such that the noise-free compensated reading of this instant is zero (held in {T})."""
        world = self._with_drag(true_wrench, linear_velocity)
        world = world - gravity_wrench(self.cfg_mass, self.cfg_cog, rot, GRAVITY)
        sensor_t = self._bias_t + self._drift_t
        if self._artefacts is not None:  # the slow terms are part of what zeroing removes; bursts are not
            sensor_t = sensor_t + self._artefacts.error(joint_speed, rot.T @ _GRAVITY_DIR, dynamic=False,
                                                        q=joint_position)
        self._offset_t = np.concatenate([rot.T @ world[:3], rot.T @ world[3:]]) + sensor_t
        self._sensor_const = self._bias_t - self._offset_t

    # ---- ground truth
    def bias_tcp(self) -> NDArray[np.float64]:
        """The current bias in {T}: ``bias_T + drift_T − offset_T`` (N, N·m)."""
        return self._bias_t + self._drift_t - self._offset_t

    def ground_truth(self) -> dict[str, Any]:
        """Sensor state for a log's sidecar (plain lists)."""
        return {
            "sensor_bias_tcp": self.bias_tcp().tolist(),
            "sensor_bias_configured_tcp": self._bias_t.tolist(),
            "sensor_drift_tcp": self._drift_t.tolist(),
            "sensor_zero_offset_tcp": self._offset_t.tolist(),
            "sensor_noise_std": self._noise_std.tolist(),
            "configured_payload": {"mass": self.cfg_mass, "cog": self.cfg_cog.tolist()},
        }
