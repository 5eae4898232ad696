"""The RTDE register file and an emulation of ur_rtde's control script (its 2 ms register loop).

The real ur_rtde client uploads a URScript that polls ``input_int_register_0`` every cycle and answers in
``output_int_register_0`` (1 = ready, 2 = done). :class:`ControlScript` does what that script does, against the
simulator, without interpreting URScript: see ``docs/how-it-works/fake-ur.md`` for the handshake.

Everything is called from the server's tick thread with the server lock held; nothing here blocks or sleeps.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from control.robot.interface import RUNTIME_PAUSED, RUNTIME_PLAYING, RUNTIME_STOPPED

RUNTIME_NAMES = {0: "STOPPING", 1: "STOPPED", 2: "PLAYING", 3: "PAUSING", 4: "PAUSED", 5: "RESUMING"}
"""runtime_state's names (RTDE guide / observed) as the dashboard reports them."""

# robot_status_bits
STATUS_POWER_ON = 1 << 0
STATUS_PROGRAM_RUNNING = 1 << 1

# output_int_register_0 values of the control script
SCRIPT_BUSY, SCRIPT_READY, SCRIPT_DONE = 0, 1, 2

# Command ids (ur_rtde RobotCommand::Type).
CMD_NAMES: dict[int, str] = {
    0: "no_cmd", 1: "moveJ", 2: "moveJ_IK", 3: "moveL", 4: "moveL_FK", 6: "forceMode", 7: "forceModeStop",
    8: "zeroFtSensor", 9: "speedJ", 10: "speedL", 11: "servoJ", 12: "servoC", 13: "setStandardDigitalOut",
    14: "setToolDigitalOut", 15: "speedStop", 16: "servoStop", 17: "setPayload", 18: "teachMode",
    19: "endTeachMode", 20: "forceModeSetDamping", 21: "forceModeSetGainScaling", 22: "setSpeedSlider",
    23: "setAnalogOutput", 24: "servoL", 25: "toolContact", 26: "getStepTime",
    27: "getActualJointPositionsHistory", 28: "getTargetWaypoint", 29: "setTcp", 30: "getInverseKinematics",
    31: "triggerProtectiveStop", 33: "stopL", 34: "stopJ", 35: "setWatchdog", 36: "isPoseWithinSafetyLimits",
    37: "isJointsWithinSafetyLimits", 38: "getJointTorques", 39: "poseTrans", 40: "getTCPOffset", 41: "jogStart",
    42: "jogStop", 43: "getForwardKinematics", 44: "getForwardKinematics", 45: "movePath",
    46: "getInverseKinematics", 47: "isSteady", 65: "setTargetPayload", 99: "kickWatchdog", 255: "stopScript",
}
REALTIME_COMMANDS = frozenset({24, 11, 9, 10, 6, 25, 26, 27, 38, 58, 66, 67, 68, 69, 70, 71})
"""The script's real-time commands (its main loop's list): processed every cycle, then "ready" again; no
done/clear handshake. Every other non-zero id is processed once and answered "done"."""

DEFAULT_SERVO_TIME = 0.002


@dataclass
class Registers:
    """The controller's general-purpose registers, shared by every RTDE client (as on the real controller)."""

    input_int: list[int] = field(default_factory=lambda: [0] * 48)
    input_double: list[float] = field(default_factory=lambda: [0.0] * 48)
    output_int: list[int] = field(default_factory=lambda: [0] * 48)
    output_double: list[float] = field(default_factory=lambda: [0.0] * 48)
    input_bits: int = 0  # 0–63
    output_bits: int = 0
    input_bit_high: dict[int, bool] = field(default_factory=dict)  # 64–127
    output_bit_high: dict[int, bool] = field(default_factory=dict)
    writes: int = 0  # data packages written; the script acts on each new one once
    int_writes: dict[int, float] = field(default_factory=dict)  # register index → wall time of the last write
    int_zeroes: dict[int, int] = field(default_factory=dict)  # register index → how many times 0 was written to it

    def write(self, fields: dict[str, Any], now: float) -> None:
        """Apply one input data package."""
        for name, value in fields.items():
            if name.startswith("input_int_register_"):
                i = int(name[19:])
                self.input_int[i] = int(value)
                self.int_writes[i] = now
                if int(value) == 0:
                    self.int_zeroes[i] = self.int_zeroes.get(i, 0) + 1
            elif name.startswith("input_double_register_"):
                self.input_double[int(name[22:])] = float(value)
            elif name == "input_bit_registers0_to_31":
                self.input_bits = (self.input_bits & ~0xFFFFFFFF) | int(value)
            elif name == "input_bit_registers32_to_63":
                self.input_bits = (self.input_bits & 0xFFFFFFFF) | (int(value) << 32)
            elif name.startswith("input_bit_register_"):
                self.input_bit_high[int(name[19:])] = bool(value)
        self.writes += 1


def async_progress_value(wr_count: int, op_id: int, value: int) -> int:
    """The script's async progress register (``write_async_progress_register``): bits 24–30 operation id,
    16–23 write count, bit 15 running, bits 0–14 progress; ``value < 0`` means no operation running."""
    reg = wr_count * 65536 + op_id * 16777216
    if value >= 0:
        reg += min(value, 32767) + 32768
    return reg


class ControlScript:
    """What ur_rtde's ``rtde_control`` URScript does each 2 ms cycle, applied to the simulator.

    The main loop is the script's own: read ``cmd`` from ``input_int_register_0``; a real-time command is
    processed and "ready" (1) is signalled; 0 signals ready; any other command is processed once (blocking
    commands — a synchronous moveJ/moveL, servoStop's ``stopl`` — hold the loop until the motion ends) and then
    "done" (2) is signalled until the client writes 0 again.

    Args:
        sim: the simulator (``control.robot.sim.engine.SimulatedUR10e`` API).
        registers: the shared register file.
        log: where to report what the emulated program does (``textmsg``-like lines).
    """

    def __init__(self, sim: Any, registers: Registers, log: Callable[[str], None] | None = None) -> None:
        self.sim = sim
        self.reg = registers
        self.log = log or (lambda msg: print(f"fake-ur: {msg}", file=sys.stderr, flush=True))
        self.runtime_state = RUNTIME_STOPPED
        self.offset = 0  # register offset: 24 when the client uses the upper register range
        self.stop_reason = ""
        self._start_at: float | None = None
        self._executing = False
        self._seen_writes = -1
        self._blocking: Callable[[], bool] | None = None  # the loop waits inside a command until this is True
        self._zeroes_at_command = 0  # Registers.int_zeroes of the command register when the command began
        self._blocking_what = ""
        self._async: str | None = None  # "move" | "stop" while the script's move/stop thread runs
        self._servoing = False
        self._watchdog_period = 0.0
        self._async_wr_count = 0
        self._async_op_id = 0
        self._unsupported_reported: set[int] = set()
        self.commands_seen: dict[int, int] = {}
        self.payload_inertia: tuple[float, ...] = (0.0,) * 6
        """What the last setTargetPayload configured (RTDE ``payload_inertia``); the simulator keeps mass and CoM."""

    # ------------------------------------------------------------------------------------------- program life
    @property
    def running(self) -> bool:
        return self.runtime_state == RUNTIME_PLAYING

    def load(self, program: str, now: float, start_delay: float = 0.05) -> None:
        """A program arrived on the script port; the control script starts after ``start_delay`` s."""
        self.offset = 24 if ("reg_offset_int = 24" in program or "# int register offset\n24" in program) else 0
        if self.runtime_state in (RUNTIME_PLAYING, RUNTIME_PAUSED):
            self.stop("replaced by a new program", quiet=True)
        self._start_at = now + start_delay

    def stop(self, reason: str, quiet: bool = False) -> None:
        """Stop the program (stopScript, watchdog, a fault, the dashboard's ``stop``)."""
        if self.runtime_state in (RUNTIME_PLAYING, RUNTIME_PAUSED) and not quiet:
            self.log(f"program stopped: {reason}")
        if self.runtime_state == RUNTIME_PLAYING and (self._servoing or self._async or self._blocking):
            self.sim.servo_stop(10.0)  # stopping a program stops the arm
        self._servoing = False
        self._async = None
        self._blocking = None
        self.runtime_state = RUNTIME_STOPPED
        self.stop_reason = reason
        self._start_at = None
        self._executing = False
        self._watchdog_period = 0.0

    def pause(self, reason: str) -> None:
        """Pause the program, as a protective stop does (runtime_state PAUSED; the script loop does not run)."""
        if self.runtime_state == RUNTIME_PLAYING:
            self.log(f"program paused: {reason}")
            self.runtime_state = RUNTIME_PAUSED
            self.stop_reason = reason
            self._blocking = None
            self._async = None
            self._servoing = False

    def resume(self) -> bool:
        """The dashboard's ``play`` on a paused program (once the protective stop is unlocked)."""
        if self.runtime_state != RUNTIME_PAUSED or self.sim.protective_stopped or self.sim.emergency_stopped:
            return False
        self.runtime_state = RUNTIME_PLAYING
        self.stop_reason = ""
        if self._executing:  # the interrupted command is over
            self._signal(SCRIPT_DONE)
        return True

    def robot_status_bits(self) -> int:
        return STATUS_POWER_ON | (STATUS_PROGRAM_RUNNING if self.running else 0)

    # ---------------------------------------------------------------------------------------------- the loop
    def step(self, now: float) -> None:
        """One control-script cycle, before the simulator's tick."""
        if self._start_at is not None and now >= self._start_at:
            self._start()
        if not self.running:
            return
        if not self.sim.connected:
            self.stop("connection lost: the control script dies with it")
            return
        if self.sim.protective_stopped or self.sim.emergency_stopped:
            self.pause("protective stop" if self.sim.protective_stopped else "emergency stop")
            return
        if self._watchdog_period > 0.0:
            last = self.reg.int_writes.get(self.offset + 0, -math.inf)
            if now - last > self._watchdog_period:
                self.stop(f"RTDE watchdog: input_int_register_{self.offset} not updated for "
                          f"{now - last:.3f} s (> {self._watchdog_period:.3f} s)")
                return
        self._poll_async()
        if self._blocking is not None:
            if not self._blocking():
                return
            self._blocking = None
            if getattr(self.sim, "move_failed", False) and self._blocking_what in ("moveJ", "moveL"):
                self._runtime_error(f"{self._blocking_what} aborted: "
                                    + (getattr(self.sim, "stop_reason", "") or "path not feasible"))
                return
            self._signal(SCRIPT_DONE)
            return
        cmd = self.reg.input_int[self.offset + 0]
        if self._executing and self.reg.int_zeroes.get(self.offset + 0, 0) != self._zeroes_at_command:
            # The client cleared the command (0) and wrote the next one before this cycle saw the 0 (two input
            # packages between two cycles): the real script's loop would have seen both; act on the clear.
            self._executing = False
            self._signal(SCRIPT_READY)
        new_write = self.reg.writes != self._seen_writes
        self._seen_writes = self.reg.writes
        if cmd in REALTIME_COMMANDS:
            if new_write:  # the real script re-reads the same registers each cycle: idempotent
                self._count(cmd)
                self._realtime(cmd)
            if self.running:
                self._signal(SCRIPT_READY)
        elif cmd == 0:
            self._executing = False
            self._signal(SCRIPT_READY)
        elif not self._executing:
            self._executing = True
            self._zeroes_at_command = self.reg.int_zeroes.get(self.offset + 0, 0)
            self._count(cmd)
            self._command(cmd)
            if self.running and self._blocking is None:
                self._signal(SCRIPT_DONE)

    def _count(self, cmd: int) -> None:
        self.commands_seen[cmd] = self.commands_seen.get(cmd, 0) + 1

    def _start(self) -> None:
        self._start_at = None
        self.runtime_state = RUNTIME_PLAYING
        self.stop_reason = ""
        self._executing = False
        self._blocking = None
        self._watchdog_period = 0.0
        self._seen_writes = self.reg.writes
        self._async_progress(-1)  # reset_async_progress()
        self._signal(SCRIPT_READY)
        self.log("RTDE Control Script Loaded (emulated)")

    # ------------------------------------------------------------------------------------------- registers
    def _d(self, i: int) -> float:
        return self.reg.input_double[self.offset + i]

    def _vec(self, start: int, n: int = 6) -> np.ndarray:
        return np.array([self._d(start + k) for k in range(n)])

    def _i(self, i: int) -> int:
        return self.reg.input_int[self.offset + i]

    def _signal(self, value: int) -> None:
        self.reg.output_int[self.offset + 0] = value

    def _out_doubles(self, values: Any) -> None:
        for k, v in enumerate(values):
            self.reg.output_double[self.offset + k] = float(v)

    def _async_progress(self, value: int) -> None:
        self._async_wr_count = 0 if self._async_wr_count >= 127 else self._async_wr_count + 1
        if value == 0:
            self._async_op_id = 0 if self._async_op_id >= 127 else self._async_op_id + 1
        self.reg.output_int[self.offset + 2] = async_progress_value(self._async_wr_count, self._async_op_id, value)

    # ------------------------------------------------------------------------------------------- commands
    def _realtime(self, cmd: int) -> None:
        if cmd == 24:  # servoL: get_inverse_kin(pose) then servoj in the servo thread (the simulator's servoL)
            ok = self.sim.servo_l(self._vec(0), self._d(8) or DEFAULT_SERVO_TIME, self._d(9), self._d(10))
            self._servoing = True
            if ok is False:
                self._refused("servoL")
        elif cmd == 11:  # servoJ
            ok = self.sim.servo_j(self._vec(0), self._d(8) or DEFAULT_SERVO_TIME, self._d(9), self._d(10))
            self._servoing = True
            if ok is False:
                self._refused("servoJ")
        elif cmd == 26:  # getStepTime
            self.reg.output_double[self.offset + 0] = float(getattr(self.sim, "tick_s", 0.002))
        elif cmd == 38:  # getJointTorques (not modelled: zeros)
            self._out_doubles([0.0] * 6)
        else:
            self._unsupported(cmd)

    # Over 80 lines on purpose: one flat branch per command code of ur_rtde's control script (the motions first),
    # so what one code does is read in one place.
    def _command(self, cmd: int) -> None:
        sim = self.sim
        if cmd in (1, 2, 3, 4):  # moveJ, moveJ_IK, moveL, moveL_FK
            self._stop_async_move()
            target = self._vec(0)
            speed, accel, asynchronous = self._d(6), self._d(7), self._i(1) == 1
            what = "moveJ" if cmd in (1, 2) else "moveL"
            try:
                if cmd == 2:
                    target = sim.kin.ik(target, sim.q)
                elif cmd == 4:
                    target = sim.kin.fk_pose(target)
            except Exception:
                self._runtime_error(f"{CMD_NAMES[cmd]}: no inverse kinematics solution")
                return
            ok = sim.move_j(target, speed, accel) if what == "moveJ" else sim.move_l(target, speed, accel)
            if not ok:
                self._refused(what)
                return
            self._servoing = False
            if asynchronous:
                self._async = "move"
                self._async_progress(0)
            else:
                self._block(what, lambda: bool(sim.motion_done))
        elif cmd == 16 or cmd == 15:  # servoStop / speedStop: kill the servo thread, stopl(deceleration) (blocking)
            self._servoing = False
            sim.servo_stop(self._d(0) or 10.0)
            self._block("servoStop", lambda: bool(sim.at_rest))
        elif cmd in (33, 34):  # stopL / stopJ, synchronous or in the stop thread
            if self._async == "stop":
                self._async = None
                self._async_progress(-1)
            else:
                self._stop_async_move()
            self._servoing = False
            sim.servo_stop(self._d(0) or 10.0)
            if self._i(1) == 1:
                self._async = "stop"
                self._async_progress(0)
            else:
                self._block(CMD_NAMES[cmd], lambda: bool(sim.at_rest))
        elif cmd == 17:  # setPayload; cog all zero = keep the current one
            mass, cog = self._d(0), self._vec(1, 3)
            if not np.any(cog):
                cog = np.asarray(sim.configured_payload[1], dtype=float)
            sim.set_payload(mass, cog)
            self.payload_inertia = (0.0,) * 6
        elif cmd == 65:  # setTargetPayload: mass, cog, inertia [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]
            mass, cog, inertia = self._d(0), self._vec(1, 3), self._vec(4, 6)
            if not np.any(cog):
                cog = np.asarray(sim.configured_payload[1], dtype=float)
            sim.set_target_payload(mass, cog, inertia[:3])
            self.payload_inertia = tuple(float(x) for x in inertia)
        elif cmd == 8:
            sim.zero_ft_sensor()
        elif cmd == 31:
            self.log("protective_stop (triggerProtectiveStop)")
            sim.trigger_protective_stop("triggerProtectiveStop")
        elif cmd == 35:
            freq = self._d(0)
            self._watchdog_period = 1.0 / freq if freq > 0 else 0.0
            self.log(f"RTDE watchdog on input_int_register_{self.offset} at ≥ {freq:g} Hz, action stop")
        elif cmd == 255:
            self.log("Received stop script!")
            self.stop("stopScript", quiet=True)
        elif cmd == 47:  # isSteady
            self.reg.output_int[self.offset + 1] = 1 if sim.at_rest else 0
        elif cmd in (43, 44):  # getForwardKinematics (actual joints / given joints)
            q = sim.q if cmd == 43 else self._vec(0)
            self._out_doubles(sim.kin.fk_pose(q))
        elif cmd in (30, 46):  # getInverseKinematics (near the actual joints / near given joints)
            qnear = sim.q if cmd == 46 or not np.any(self._vec(6)) else self._vec(6)
            try:
                self._out_doubles(sim.kin.ik(self._vec(0), qnear))
            except Exception:
                self._runtime_error("get_inverse_kin: no solution")
        elif cmd in (36, 37):  # isPoseWithinSafetyLimits / isJointsWithinSafetyLimits
            self.reg.output_int[self.offset + 1] = 1 if self._within_limits(cmd) else 0
        elif cmd == 40:  # getTCPOffset: the TCP is the flange here
            self._out_doubles([0.0] * 6)
        elif cmd == 99:  # kickWatchdog: the register write itself is the kick
            pass
        else:
            self._unsupported(cmd)

    def _within_limits(self, cmd: int) -> bool:
        sim = self.sim
        try:
            q = sim.kin.ik(self._vec(0), sim.q) if cmd == 36 else self._vec(0)
        except Exception:
            return False
        lo = np.asarray(sim.kin.limits.position_min, dtype=float)
        hi = np.asarray(sim.kin.limits.position_max, dtype=float)
        return bool(np.all(q >= lo) and np.all(q <= hi))

    def _block(self, what: str, done: Callable[[], bool]) -> None:
        self._blocking = done
        self._blocking_what = what

    def _refused(self, what: str) -> None:
        """The simulator refused a motion: a protective stop pauses the program (this cycle); anything else is
        the URScript runtime error the real script would hit (no IK solution, joint limit): the program stops."""
        if self.sim.protective_stopped or self.sim.emergency_stopped:
            self.pause(f"{what} refused: " + (getattr(self.sim, "stop_reason", "") or "protective stop"))
        else:
            self._runtime_error(f"{what}: no inverse kinematics solution or target beyond a joint limit")

    def _runtime_error(self, message: str) -> None:
        self.stop(f"URScript runtime error: {message}")

    def _unsupported(self, cmd: int) -> None:
        if cmd not in self._unsupported_reported:
            self._unsupported_reported.add(cmd)
            self.log(f"command {cmd} ({CMD_NAMES.get(cmd, 'unknown')}) is not emulated; acknowledged, no effect")

    # --------------------------------------------------------------------------------------------- motions
    def _poll_async(self) -> None:
        if self._async == "move" and self.sim.motion_done:
            self._async = None
            self._async_progress(-1)
        elif self._async == "stop" and self.sim.at_rest:
            self._async = None
            self._async_progress(-1)

    def _stop_async_move(self) -> None:
        """The script's ``stop_async_move``: kill the move thread (the next motion command takes over)."""
        if self._async == "move":
            self._async = None
            self._async_progress(-1)
