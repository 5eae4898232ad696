"""The fake UR controller's RTDE outputs: one getter per output name of a client's recipe, reading the simulator's
snapshot of the tick (memoised per tick: every client's package of one tick shows the same values), the registers
and the control script's state. Outputs the simulator has no model for read as a UR at rest reports them
(zero currents, nominal voltages and temperatures). No I/O.
"""

from __future__ import annotations

from typing import Any, Callable


from control.robot.fake_ur import protocol
from trajectories.frames import GRAVITY, rotvec_to_matrix


class RTDEOutputs:
    """The output getters of the controller ``ur`` (a :class:`control.robot.fake_ur.server.FakeUR`: its ``sim``,
    ``registers``, ``script`` and ``stats``)."""

    def __init__(self, ur: Any) -> None:
        self.ur = ur
        self._memo: dict[str, Any] = {}
        self._constant: dict[str, Any] = {}
        self._getters = self._build_getters()

    def new_tick(self) -> None:
        """Forget the memoised values: the simulator ticked."""
        self._memo.clear()

    def _m(self, key: str, fn: Callable[[], Any]) -> Any:
        v = self._memo.get(key)
        if v is None:
            v = self._memo[key] = fn()
        return v

    def getter(self, name: str) -> Callable[[], Any]:
        """A function returning the current value of output ``name`` (resolved once per recipe)."""
        getter = self._getters.get(name)
        if getter is not None:
            return getter
        reg = self.ur.registers
        for prefix, table in (("output_int_register_", reg.output_int), ("output_double_register_", reg.output_double),
                              ("input_int_register_", reg.input_int), ("input_double_register_", reg.input_double)):
            if name.startswith(prefix):
                i = int(name[len(prefix):])
                return lambda table=table, i=i: table[i]  # type: ignore[misc]
        if name.startswith("output_bit_register_"):
            i = int(name[20:])
            return lambda: reg.output_bit_high.get(i, False)
        if name.startswith("input_bit_register_"):
            i = int(name[19:])
            return lambda: reg.input_bit_high.get(i, False)
        zero = self._zero(name)
        return lambda: zero

    def _zero(self, name: str) -> Any:
        v = self._constant.get(name)
        if v is None:
            t = protocol.OUTPUT_TYPES[name]
            fmt = protocol.TYPE_FORMATS[t]
            n = protocol.TYPE_SIZES.get(fmt, 1)
            zero: Any = False if t == "BOOL" else (0.0 if "d" in fmt else 0)
            v = self._constant[name] = (zero,) * n if n > 1 else zero
        return v

    def _build_getters(self) -> dict[str, Callable[[], Any]]:
        ur = self.ur
        sim = ur.sim
        m = self._m

        def snap() -> Any:
            return m("snap", lambda: sim.snapshot)

        def vec(attr: str) -> Callable[[], tuple[float, ...]]:
            return lambda: m(attr, lambda: tuple(getattr(snap(), attr).tolist()))

        def accelerometer() -> tuple[float, ...]:
            # Specific force in the tool frame: (a − g) in {T}; at rest [0, 0, 9.81] rotated into the tool.
            s_ = snap()
            r = rotvec_to_matrix(s_.tcp_pose[3:])
            return tuple((r.T @ (s_.tcp_acceleration[:3] - GRAVITY)).tolist())

        zeros6 = (0.0,) * 6
        g: dict[str, Callable[[], Any]] = {
            "timestamp": lambda: float(snap().time),
            "target_q": vec("target_q"),  # the controller's joint set-point (servo mode), else the actual joints
            "target_qd": vec("target_qd"),
            "target_qdd": vec("qdd"),
            "target_current": lambda: zeros6,
            "target_moment": lambda: zeros6,
            "actual_q": vec("q"),
            "actual_qd": vec("qd"),
            "actual_current": lambda: zeros6,
            "joint_control_output": lambda: zeros6,
            "actual_TCP_pose": vec("tcp_pose"),
            "actual_TCP_speed": vec("tcp_speed"),
            "actual_TCP_force": vec("tcp_force"),
            "target_TCP_pose": vec("target_tcp_pose"),
            "target_TCP_speed": vec("tcp_speed"),
            "ft_raw_wrench": vec("ft_raw_wrench"),
            "joint_temperatures": lambda: (32.0,) * 6,
            "actual_execution_time": lambda: 1e3 * (ur.stats.tick_compute_s[-1] if ur.stats.tick_compute_s else 0.0),
            "robot_mode": lambda: int(sim.robot_mode),
            "joint_mode": lambda: (253,) * 6,  # JOINT_RUNNING_MODE
            "safety_mode": lambda: int(sim.safety_mode),
            "safety_status": lambda: int(sim.safety_mode),
            "safety_status_bits": lambda: int(sim.safety_status_bits),
            "robot_status_bits": lambda: ur.script.robot_status_bits(),
            "runtime_state": lambda: int(ur.script.runtime_state),
            "actual_tool_accelerometer": accelerometer,
            "speed_scaling": lambda: 1.0,
            "target_speed_fraction": lambda: 1.0,
            "actual_main_voltage": lambda: 48.0,
            "actual_robot_voltage": lambda: 48.0,
            "actual_robot_current": lambda: 1.2,
            "actual_joint_voltage": lambda: (47.5,) * 6,
            "payload": lambda: float(sim.configured_payload[0]),
            "payload_cog": lambda: tuple(float(x) for x in sim.configured_payload[1]),
            "payload_inertia": lambda: ur.script.payload_inertia,
            "output_bit_registers0_to_31": lambda: ur.registers.output_bits & 0xFFFFFFFF,
            "output_bit_registers32_to_63": lambda: ur.registers.output_bits >> 32,
            "input_bit_registers0_to_31": lambda: ur.registers.input_bits & 0xFFFFFFFF,
            "input_bit_registers32_to_63": lambda: ur.registers.input_bits >> 32,
            "tool_output_voltage": lambda: 24,
            "tool_temperature": lambda: 35.0,
        }
        return g
