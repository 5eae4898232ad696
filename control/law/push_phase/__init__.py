"""Inertial-reaction compensation for the push phase, and the stability limits of that feedback.

Pure math: no I/O. The derivation and the stability region are in ``docs/how-it-works/push-phase.md``, the measured
figures in ``docs/results.md``.

Why
---
The F/T sensor sits between the flange and the physical mock-up, so it reads the external wrench *minus* the
mock-up's own inertial reaction (``docs/reference/conventions.md``). With the UR controller's payload configured to the
identified ``(m, c)`` its gravity is removed and, with ``c_w = R c``, ``I_w = R I_c Rᵀ`` and the CoM acceleration
``a_c = a_o + α × c_w + ω × (ω × c_w)``::

    F_read = F_ext − m a_c
    τ_read = τ_ext,TCP − c_w × m a_c − (I_w α + ω × I_w ω)

Fed unchanged to the admittance model ``m_v a = F − b v`` while the robot tracks the model (``a_c ≈ a``), the body
responds as ``(m_v + m) a = F_ext − b v``: a push transfers only ``m_v / (m_v + m)`` of its impulse to the emulated
body (one half when the virtual and physical masses match), and the rotation likewise sees ``I_v + I_p``.

What
----
:class:`InertialCompensator` adds back ``g · w_inertial`` (``g`` = ``compensation_gain``) with::

    w_inertial = [ m a_c ,  c_w × m a_c + I_w α + ω × I_w ω ]         (N, N·m; world axes, about the TCP)

from the identified payload and an estimate of the motion ``(a_o, ω, α)``:

* ``"commanded"``: the emulated body's own last step, one control step behind,
  ``a = (v_k − v_{k−1})/dt``, ``α = (ω_k − ω_{k−1})/dt``, ``ω = ω_k``: noise-free, deterministic from the model state.
* ``"measured"``: the robot's joints, ``[v, ω] = J(q) q̇`` and ``[a_o, α] = J(q) q̈ + J̇ q̇`` with
  ``q̈ = (q̇_k − q̇_{k−1})/dt`` (half a step behind the sensor; differencing noise), optionally smoothed.

When the UR's configured payload ``(m_cfg, c_cfg)`` differs from the identified one, the reading also carries the
gravity residual ``G(R) = [(m − m_cfg) g, c_w × m g − c_cfg,w × m_cfg g]``; the static bias calibrated at ``R0``
removed ``G(R0)``, so the compensator also subtracts ``G(R) − G(R0)``.

The torque path
---------------
Eq. 13 moves the filtered torque to the CoM, ``τ_CoM = τ_filt − c_w × F_filt``. Two things matter:

1. The compensation must add the torque ``c_w × m a_c`` together with the force ``m a_c``. Compensating the force
   alone makes Eq. 13 subtract ``c_w × m a_c`` once more: ``τ_CoM = τ_ext,CoM − I_w α − ω × I_w ω − c_w × m a_c``,
   a spurious torque that grows with the push. :func:`control.payload.inertial_reaction` is consistent by construction, and with
   it ``τ_CoM = τ_ext,CoM`` exactly (plus estimate errors).
2. Eq. 13 is linear but the conditioning before it is not: per-axis deadbands, separate confirmation counters and
   different EMA coefficients for force and torque process ``τ_TCP = τ_CoM + c_w × F`` and ``F`` differently, so
   ``EMA_τ(db(τ_TCP)) − c_w × EMA_F(db(F)) ≠ EMA_τ(db(τ_CoM))``. A push through the CoM (``τ_CoM = 0``) then drives a
   rotation of up to the deadband (0.2 N·m per axis) during every rise and fall of the force, and through the
   filter mismatch, ``c_w × F`` times the difference of the two EMA step responses. The fix
   (``com_referenced_torque``) conditions the torque *about the CoM*: :func:`wrench_about_com` before the deadband,
   :func:`wrench_about_tcp` with the filtered force after the EMA, so the logged filtered torque is still about the TCP
   and the model's own Eq. 13 recovers the conditioned CoM torque. The force gating of the torque (Section 2.3)
   stays right: contact always has a force, and with the compensation the force reading is ``≈ F_ext`` so the gate
   opens and closes with the real contact.

Stability
---------
The compensation is a positive feedback of the measured or commanded acceleration through the EMA, the model and the
servo. :func:`closed_loop_matrix` builds the exact discrete-time closed loop of one channel (translation per axis, or
rotation about one principal axis) with the simulator's two-stage servo (:class:`ServoModel`), and
:func:`check_compensation_settings` refuses settings whose loop is not stable with the compensation 30 % stronger
(:class:`CompensationSettingsError`, a :class:`~control.config.ConfigError`).

The improved step
-----------------
:class:`PushPhasePipeline` (used by :class:`control.law.controller.AdmittanceController` when
``inertial_compensation`` is on) adds, besides the compensation and the CoM torque, the :class:`ImpulseGate` (what
Eq. 8's confirmation and Eq. 7's deadband cut out of a confirmed contact) and one EMA coefficient with
impulse-preserving switching (Eq. 9's speed switch multiplies what is left in the filter by up to 3.9).

Modules: :mod:`.settings` (the options), :mod:`.compensator` (the wrench math and the inertial compensator),
:mod:`.gate` (the impulse gate), :mod:`.pipeline` (the improved step), :mod:`.stability` (the loop's poles and the
settings check).
"""
