"""The loopback UR controller (``control fake-ur``) against the real, unmodified ur_rtde client on 127.0.0.1.

Every test here is marked ``loopback``: the ports are fixed (30004, 29999, 30003), so these tests must never
run two at a time (``pytest -m loopback`` in one process; ``-m "not loopback"`` for parallel runs). Servers are
started by context managers that always stop them and wait for the ports to be free, even when a test fails.

Nothing here asserts on wall-clock timing: rates are checked by counting packets per simulator tick, lags in
simulated time (the stream's own timestamps).
"""

from __future__ import annotations

import math
import os
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import pinocchio as pin
import pytest
import yaml

from control.robot.fake_ur import protocol as P
from control.robot.fake_ur.dashboard import answer as dashboard_answer
from control.robot.fake_ur.harness import FakeURProcess, ports_free, wait_ports_free
from control.robot.fake_ur.registers import (REALTIME_COMMANDS, SCRIPT_DONE, SCRIPT_READY, ControlScript, Registers,
                                             async_progress_value)
from control.robot.fake_ur.server import FakeUR, FakeURError, check_bind_address
from control.robot.interface import RUNTIME_PAUSED, RUNTIME_PLAYING, RUNTIME_STOPPED
from control.payload import gravity_wrench

pytestmark = pytest.mark.loopback

# The stand-in binds UR's fixed ports (30004, 29999, 30003); an address of its own in 127.0.0.0/8 (all loopback on
# Linux) per test process keeps two test runs on one machine (two CI jobs) from colliding on them.
HOST = f"127.0.0.{2 + os.getpid() % 250}"
# ur-rtde is a hard dependency: a broken install fails here, loudly, instead of skipping the suite.
import rtde_control  # noqa: E402
import rtde_receive  # noqa: E402


def wait_until(predicate: Callable[[], Any], timeout: float = 5.0, poll: float = 0.005) -> Any:
    """Poll ``predicate`` until truthy; returns its last value (a generous timeout, not a timing assertion)."""
    deadline = time.monotonic() + timeout
    value = predicate()
    while not value and time.monotonic() < deadline:
        time.sleep(poll)
        value = predicate()
    return value


# ------------------------------------------------------------------------------------------------ fixtures


@pytest.fixture(scope="class")
def server() -> Iterator[FakeURProcess]:
    """One stand-in (default scenario) for the tests of one class, in a subprocess (ur_rtde's constructors
    hold the GIL, so the server cannot share this process with them); stopped before the next class or test
    that starts its own."""
    with FakeURProcess(host=HOST) as ur:
        yield ur
    assert ports_free(HOST)


@pytest.fixture
def rx(server: FakeURProcess) -> Iterator[Any]:
    r = rtde_receive.RTDEReceiveInterface(HOST, 500.0)
    try:
        yield r
    finally:
        r.disconnect()


@pytest.fixture
def ctrl(server: FakeURProcess, rx: Any) -> Iterator[Any]:
    c = rtde_control.RTDEControlInterface(HOST, 500.0)
    try:
        yield c
    finally:
        try:
            if c.isConnected():
                c.servoStop()
                c.stopScript()
            c.disconnect()
        except RuntimeError:
            pass


def frozen_state(server: FakeURProcess, rx: Any) -> dict[str, Any]:
    """Hold the simulator and wait until the receive interface has the held tick; the caller thaws."""
    server.dashboard("fakeur freeze")
    state = server.state()
    assert wait_until(lambda: rx.getTimestamp() == state["time"], timeout=5.0), "stream never showed the held tick"
    return state


def write_scenario(path: Path, **overrides: Any) -> Path:
    """The default scenario with some keys replaced (faults, pushes)."""
    from configs import SCENARIO_DIR

    data = yaml.safe_load((SCENARIO_DIR / "default.yaml").read_text())
    data.update(overrides)
    path.write_text(yaml.safe_dump(data))
    return path


# -------------------------------------------------------------------------------- protocol (no sockets)


def test_recipes_pack_the_controller_types_and_refuse_unknown_names() -> None:
    recipe = P.make_output_recipe(1, ["timestamp", "actual_q", "robot_mode", "runtime_state",
                                      "actual_digital_input_bits", "joint_mode", "payload_cog"], 500.0)
    assert recipe.valid and recipe.types == ["DOUBLE", "VECTOR6D", "INT32", "UINT32", "UINT64", "VECTOR6INT32",
                                             "VECTOR3D"]
    body = recipe.pack([1.5, tuple(range(6)), 7, 2, 1 << 40, (253,) * 6, (0.1, 0.2, 0.3)])
    assert len(body) == 1 + 8 + 48 + 4 + 4 + 8 + 24 + 24
    assert recipe.unpack(body)["robot_mode"] == 7
    assert P.split_names(b"a,b,") == ["a", "b"]  # ur_rtde ends its lists with a comma
    bad = P.make_output_recipe(1, ["actual_q", "no_such_output"], 500.0)
    assert not bad.valid and bad.types == ["VECTOR6D", P.NOT_FOUND] and bad.reply()[0] == 0
    taken = P.make_input_recipe(1, ["input_int_register_0", "input_double_register_0"], {"input_int_register_0"})
    assert not taken.valid and taken.types[0] == P.IN_USE
    # Names a real e-Series knows but ur_rtde's receive interface does not ask for are still served.
    assert all(P.output_type(n) != P.NOT_FOUND for n in ("elbow_position", "actual_current_window",
                                                         "output_bit_register_64", "input_double_register_47"))
    assert P.output_type("output_int_register_48") == P.NOT_FOUND


def test_only_loopback_addresses_are_served_without_allow_remote() -> None:
    assert check_bind_address("127.0.0.1") == "127.0.0.1"
    assert check_bind_address("localhost") == "127.0.0.1"
    for host in ("0.0.0.0", "192.168.1.10", "10.0.0.2"):
        with pytest.raises(FakeURError, match="--allow-remote"):
            check_bind_address(host)
        with pytest.raises(FakeURError):
            FakeUR(sim=object(), host=host)  # refused before anything is bound
    assert check_bind_address("192.168.1.10", allow_remote=True) == "192.168.1.10"
    rc = subprocess.run([sys.executable, "-m", "control.cli", "fake-ur", "--host", "0.0.0.0", "--duration", "0.1"],
                        capture_output=True, text=True, timeout=60)
    assert rc.returncode == 2 and "not a loopback address" in rc.stderr


class _StubSim:
    """The simulator API the control script uses, recording calls (no physics)."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, tuple[Any, ...]]] = []
        self.protective_stopped = self.emergency_stopped = False
        self.connected = True
        self.motion_done = True
        self.at_rest = True
        self.configured_payload = (0.0, np.zeros(3))
        self.q = np.zeros(6)
        self.move_failed = False
        self.stop_reason = ""

    def __getattr__(self, name: str) -> Callable[..., bool]:
        def call(*args: Any) -> bool:
            self.calls.append((name, args))
            if name == "set_payload":
                self.configured_payload = (args[0], np.asarray(args[1]))
            if name in ("move_l", "move_j"):
                self.motion_done = False
            if name == "trigger_protective_stop":
                self.protective_stopped = True
            return True
        return call


def _script() -> tuple[ControlScript, _StubSim, Registers]:
    sim, reg = _StubSim(), Registers()
    script = ControlScript(sim, reg, log=lambda msg: None)
    script.load("textmsg(\"RTDE Control Script Loaded\")", now=0.0, start_delay=0.0)
    script.step(0.0)
    assert script.runtime_state == RUNTIME_PLAYING and reg.output_int[0] == SCRIPT_READY
    return script, sim, reg


def test_control_script_handshake_done_then_ready_after_clear() -> None:
    script, sim, reg = _script()
    reg.write({"input_int_register_0": 17, "input_double_register_0": 2.0, "input_double_register_1": 0.0,
               "input_double_register_2": 0.0, "input_double_register_3": 0.1}, now=0.0)
    script.step(0.002)
    assert sim.calls[-1][0] == "set_payload" and sim.calls[-1][1][0] == 2.0
    assert reg.output_int[0] == SCRIPT_DONE
    script.step(0.004)  # still the same command: processed once only
    assert sum(1 for c in sim.calls if c[0] == "set_payload") == 1 and reg.output_int[0] == SCRIPT_DONE
    reg.write({"input_int_register_0": 0}, now=0.004)
    script.step(0.006)
    assert reg.output_int[0] == SCRIPT_READY
    # setPayload with an all-zero CoM keeps the configured CoM (as the real script's get_target_payload_cog()).
    reg.write({"input_int_register_0": 17, "input_double_register_0": 3.0, "input_double_register_1": 0.0,
               "input_double_register_2": 0.0, "input_double_register_3": 0.0}, now=0.006)
    script.step(0.008)
    assert sim.calls[-1][1][0] == 3.0 and sim.calls[-1][1][1].tolist() == [0.0, 0.0, 0.1]


def test_a_clear_and_the_next_command_between_two_cycles_run_the_next_command() -> None:
    """Two input packages between two script cycles (a loaded machine): the clear (0) of a finished setPayload and the
    next command. The stand-in used to see only the new command while still "executing" the old one, ignore it and
    keep signalling done, so the client took a move that never ran for finished."""
    script, sim, reg = _script()
    payload = {"input_double_register_0": 2.0, "input_double_register_1": 0.0, "input_double_register_2": 0.0,
               "input_double_register_3": 0.1}
    reg.write({"input_int_register_0": 17, **payload}, now=0.0)
    script.step(0.002)
    assert reg.output_int[0] == SCRIPT_DONE
    pose = {f"input_double_register_{i}": 0.1 * i for i in range(11)}
    reg.write({"input_int_register_0": 0}, now=0.0025)
    reg.write({"input_int_register_0": 3, "input_int_register_1": 0, **pose}, now=0.003)  # a blocking moveL
    script.step(0.004)
    assert sim.calls[-1][0] == "move_l" and reg.output_int[0] != SCRIPT_DONE  # running, not "done"
    sim.motion_done = True
    script.step(0.006)
    assert reg.output_int[0] == SCRIPT_DONE


def test_control_script_realtime_servo_blocking_move_and_async_progress() -> None:
    script, sim, reg = _script()
    assert 24 in REALTIME_COMMANDS and 1 not in REALTIME_COMMANDS
    pose = {f"input_double_register_{i}": 0.1 * i for i in range(11)}
    reg.write({"input_int_register_0": 24, **pose}, now=0.0)
    script.step(0.002)
    assert sim.calls[-1][0] == "servo_l" and reg.output_int[0] == SCRIPT_READY  # fire and forget
    reg.write({"input_int_register_0": 3, "input_int_register_1": 0, **pose}, now=0.002)
    script.step(0.004)
    assert sim.calls[-1][0] == "move_l" and reg.output_int[0] == SCRIPT_READY  # blocked inside movel
    script.step(0.006)
    assert reg.output_int[0] != SCRIPT_DONE
    sim.motion_done = True
    script.step(0.008)
    assert reg.output_int[0] == SCRIPT_DONE
    reg.write({"input_int_register_0": 0}, now=0.008)
    script.step(0.010)
    reg.write({"input_int_register_0": 1, "input_int_register_1": 1, **pose}, now=0.010)  # async moveJ
    script.step(0.012)
    assert reg.output_int[0] == SCRIPT_DONE
    assert reg.output_int[2] & 0x8000  # "running" bit of the async progress register
    sim.motion_done = True
    script.step(0.014)
    assert not reg.output_int[2] & 0x8000
    assert async_progress_value(3, 2, -1) == 3 * 65536 + 2 * 16777216
    assert async_progress_value(1, 1, 5) == 65536 + 16777216 + 32768 + 5


def test_control_script_watchdog_stop_script_and_protective_stop() -> None:
    script, sim, reg = _script()
    reg.write({"input_int_register_0": 35, "input_double_register_0": 10.0}, now=1.0)
    script.step(1.0)
    reg.write({"input_int_register_0": 0}, now=1.05)
    script.step(1.09)
    assert script.running
    script.step(1.16)  # > 0.1 s since the last write of input_int_register_0
    assert script.runtime_state == RUNTIME_STOPPED and "watchdog" in script.stop_reason
    script, sim, reg = _script()
    reg.write({"input_int_register_0": 31}, now=0.0)
    script.step(0.002)
    script.step(0.004)
    assert script.runtime_state == RUNTIME_PAUSED and "protective" in script.stop_reason
    assert not script.robot_status_bits() & 2
    script, sim, reg = _script()
    reg.write({"input_int_register_0": 255}, now=0.0)
    script.step(0.002)
    assert script.runtime_state == RUNTIME_STOPPED


def test_dashboard_answers_like_polyscope() -> None:
    class Ctl:
        script = type("S", (), {"runtime_state": RUNTIME_PLAYING, "running": True})()
        sim = type("Sim", (), {"robot_mode": 7, "safety_mode": 1})()

        def dashboard_stop(self) -> None: ...

        def dashboard_unlock_protective_stop(self) -> bool:
            return True

        def dashboard_extension(self, request: str) -> str:
            return "ext"

    ctl = Ctl()
    assert P.CONTROLLER_VERSION[0] >= 5
    version = dashboard_answer("PolyscopeVersion", ctl)  # type: ignore[arg-type]
    assert any(part.count(".") == 3 for part in version.split())
    assert dashboard_answer("get serial number", ctl).isdigit()  # type: ignore[arg-type]
    assert dashboard_answer("is in remote control", ctl) == "true"  # type: ignore[arg-type]
    assert dashboard_answer("programState", ctl).startswith("PLAYING")  # type: ignore[arg-type]
    assert dashboard_answer("robotmode", ctl) == "Robotmode: RUNNING"  # type: ignore[arg-type]
    assert dashboard_answer("fakeur state", ctl) == "ext"  # type: ignore[arg-type]
    assert dashboard_answer("frobnicate", ctl).startswith("could not understand")  # type: ignore[arg-type]


def _raw_stream_timestamps(n: int, frequency: float) -> np.ndarray:
    """A minimal RTDE client (protocol v2) reading ``n`` packages of ``timestamp``; returns the differences."""
    with socket.create_connection((HOST, 30004), timeout=5.0) as sock:
        def request(msg_type: int, body: bytes = b"") -> bytes:
            sock.sendall(P.pack_message(msg_type, body))
            t, reply = P.read_message(sock)
            assert t == msg_type
            return reply

        assert request(P.REQUEST_PROTOCOL_VERSION, struct.pack(">H", 2)) == b"\x01"
        major = struct.unpack(">IIII", request(P.GET_URCONTROL_VERSION))[0]
        assert major >= 5
        reply = request(P.CONTROL_PACKAGE_SETUP_OUTPUTS, struct.pack(">d", frequency) + b"timestamp,actual_q")
        assert reply[1:] == b"DOUBLE,VECTOR6D"
        assert request(P.CONTROL_PACKAGE_START) == b"\x01"
        stamps = []
        while len(stamps) < n:
            t, body = P.read_message(sock)
            if t == P.DATA_PACKAGE:
                stamps.append(struct.unpack_from(">d", body, 1)[0])
    return np.diff(stamps)

def _same_pose(a: Any, b: Any, tol: float = 1e-7) -> bool:
    """Same position and rotation (the tool points down: angle π, where r and −r are the same rotation)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return bool(np.allclose(a[:3], b[:3], atol=tol) and np.allclose(pin.exp3(a[3:]), pin.exp3(b[3:]), atol=tol))


def _dashboard_reachable(server: FakeURProcess) -> bool:
    try:
        return server.dashboard("fakeur stats").startswith("{")
    except OSError:
        return False


class TestAgainstTheDefaultScenario:
    """The receive and control interfaces, and faults injected through the dashboard, on one stand-in."""

    # ------------------------------------------------------------------------------------- receive interface


    def test_receive_interface_default_recipe_streams_every_tick(self, server: FakeURProcess, rx: Any) -> None:
        """The receive interface's full default recipe (~58 outputs) is accepted and streamed at 500 Hz: one
        data package per 2 ms controller tick, consecutive timestamps exactly one tick apart."""
        assert rx.isConnected()
        t0 = rx.getTimestamp()
        assert wait_until(lambda: rx.getTimestamp() > t0 + 0.1)
        clients = server.stats()["clients"]
        mine = [c for c in clients if c["outputs"] > 50]
        assert len(mine) == 1 and mine[0]["frequency"] == 500.0 and mine[0]["decimation"] == 1
        # Timestamps seen by the client are whole ticks of the simulator.
        seen = set()
        deadline = time.monotonic() + 0.3
        while time.monotonic() < deadline:
            seen.add(rx.getTimestamp())
        ticks = np.array(sorted(seen)) / 0.002
        assert np.allclose(ticks, np.round(ticks), atol=1e-6) and len(seen) > 10
        # Every tick, one package: the raw protocol client below sees no gap and no repeat.
        assert _raw_stream_timestamps(n=200, frequency=500.0).tolist() == pytest.approx([0.002] * 199, abs=1e-12)
        assert _raw_stream_timestamps(n=20, frequency=125.0).tolist() == pytest.approx([0.008] * 19, abs=1e-12)


    def test_receive_values_match_the_simulator_state(self, server: FakeURProcess, rx: Any, ctrl: Any) -> None:
        """Pose, speed, force, raw wrench, q, qd, target pose, safety and modes equal the simulator's tick
        exactly (the simulator held on one tick mid-motion, so the speeds are not zero)."""
        q = rx.getActualQ()
        target = list(q)
        target[0] += 0.3
        assert ctrl.moveJ(target, 0.5, 1.0, True)
        assert wait_until(lambda: max(abs(v) for v in rx.getActualQd()) > 0.05)
        try:
            state = frozen_state(server, rx)
            assert rx.getActualTCPPose() == state["tcp_pose"]
            assert rx.getActualTCPSpeed() == state["tcp_speed"]
            assert rx.getActualTCPForce() == state["tcp_force"]
            assert rx.getFtRawWrench() == state["ft_raw_wrench"]
            assert rx.getActualQ() == state["q"]
            assert rx.getActualQd() == state["qd"]
            assert rx.getTargetTCPPose() == state["target_tcp_pose"]
            assert max(abs(v) for v in state["qd"]) > 0.05
            assert rx.getSafetyMode() == state["safety_mode"] == 1
            assert rx.getSafetyStatusBits() == state["safety_status_bits"] == 1
            assert rx.getRobotMode() == state["robot_mode"] == 7
            assert rx.getRuntimeState() == state["runtime_state"] == 2
            assert not rx.isProtectiveStopped() and not rx.isEmergencyStopped()
            assert rx.getRobotStatus() & 0b11 == 0b11  # power on, program running
        finally:
            server.dashboard("fakeur thaw")
        assert ctrl.servoStop()


    def test_target_q_is_the_servo_set_point_not_the_actual_joints(self, server: FakeURProcess, rx: Any,
                                                                  ctrl: Any) -> None:
        """During a servoL stream the controller's joint set-point (target_q, target_qd) leads the joints; the
        stream carries the simulator's set-point, not a copy of actual_q.

        The joint servo has velocity feed-forward, so on a straight ramp the joints catch up with the set-point
        (lag → 0 in about 5/√gain = 0.3 s: a CI run saw 5e-5 rad); they lag it only while it accelerates, by
        q̈_s/gain. The target therefore goes round a 20 mm circle at 1 Hz (0.79 m/s² centripetal, about
        3e-3 rad of lag), and the simulator is held while the stream still runs."""
        import threading

        start = rx.getActualTCPPose()
        streamed = threading.Event()
        done = threading.Event()
        refused: list[int] = []

        def stream() -> None:
            i = 0
            while not done.is_set() and i < 5000:
                t_start = ctrl.initPeriod()
                phase = 2.0 * math.pi * 1.0 * i * 0.002
                target = list(start)
                target[1] += 0.02 * math.sin(phase)
                target[2] += 0.02 * (1.0 - math.cos(phase))
                if not ctrl.servoL(target, 0.0, 0.0, 0.002, 0.1, 300):
                    refused.append(i)
                ctrl.waitPeriod(t_start)
                i += 1
                if i == 150:
                    streamed.set()

        streamer = threading.Thread(target=stream, daemon=True)
        streamer.start()
        try:
            assert streamed.wait(timeout=30.0), "the servoL stream never reached 150 periods"
            state = frozen_state(server, rx)
            done.set()
            streamer.join(timeout=10.0)
            assert rx.getTargetQ() == state["target_q"] and rx.getTargetQd() == state["target_qd"]
            assert rx.getActualQ() == state["q"]
            assert max(abs(a - b) for a, b in zip(state["target_q"], state["q"])) > 1e-4  # the set-point leads
            assert not refused, f"servoL refused at periods {refused[:5]}"
        finally:
            done.set()
            server.dashboard("fakeur thaw")
        streamer.join(timeout=10.0)
        assert ctrl.servoStop()

    def test_receive_interface_refuses_names_the_controller_does_not_know(self, server: FakeURProcess) -> None:
        ok = rtde_receive.RTDEReceiveInterface(HOST, 500.0, ["timestamp", "actual_q", "elbow_position"])
        try:
            assert wait_until(lambda: ok.getTimestamp() > 0.0)
        finally:
            ok.disconnect()
        with pytest.raises(RuntimeError):
            rtde_receive.RTDEReceiveInterface(HOST, 500.0, ["timestamp", "actual_q", "no_such_output"])


    # ------------------------------------------------------------------------------------- control interface


    def test_move_l_reaches_the_pose_and_move_j_async_reports_progress(self, rx: Any, ctrl: Any) -> None:
        start = rx.getActualTCPPose()
        goal = list(start)
        goal[0] += 0.05
        goal[1] -= 0.03
        goal[2] += 0.04
        assert ctrl.moveL(goal, 0.25, 1.2)  # blocking: returns when the motion is over
        # The "done" register and the receive stream travel on two connections: the receive interface's thread
        # may still be one package behind the control interface's when moveL returns.
        assert wait_until(lambda: max(abs(v) for v in rx.getActualQd()) == 0.0, timeout=1.0)
        assert _same_pose(rx.getActualTCPPose(), goal)
        assert ctrl.moveL(start, 0.25, 1.2, True)  # asynchronous: returns at once
        assert ctrl.getAsyncOperationProgress() >= 0
        assert wait_until(lambda: ctrl.getAsyncOperationProgress() < 0, timeout=10.0)
        assert _same_pose(rx.getActualTCPPose(), start)
        q = rx.getActualQ()
        q_goal = list(q)
        q_goal[5] += 0.2
        assert ctrl.moveJ(q_goal, 1.0, 2.0)
        assert np.allclose(rx.getActualQ(), q_goal, atol=1e-12)
        assert ctrl.moveJ(q, 1.0, 2.0)


    def test_servo_l_follows_with_a_realistic_lag(self, rx: Any, ctrl: Any) -> None:
        """2 s of servoL at 500 Hz along a ramp: the actual pose follows the streamed target with a lag of about
        the lookahead time (the simulator's T_lag = lookahead + 2.5/gain = 0.108 s here). Times are the stream's
        (simulated) timestamps, so a loaded machine changes the samples, not the measured lag."""
        lookahead, gain, speed = 0.1, 300.0, 0.05
        start = rx.getActualTCPPose()
        samples = []
        for i in range(1000):
            t_start = ctrl.initPeriod()
            target = list(start)
            target[1] += speed * min(i, 750) * 0.002  # 1.5 s ramp, 0.5 s hold
            assert ctrl.servoL(target, 0.0, 0.0, 0.002, lookahead, gain)
            samples.append((rx.getTimestamp(), target[1], rx.getActualTCPPose()[1]))
            ctrl.waitPeriod(t_start)
        assert ctrl.servoStop()
        t, target_y, actual_y = (np.array(c) for c in zip(*samples))
        # Lag: for each actual sample late in the ramp, when was that position commanded?
        ramp = (actual_y - start[1] > 0.03) & (actual_y - start[1] < 0.06)
        assert ramp.sum() > 50
        rising = np.concatenate([[True], np.diff(target_y) > 0])
        t_target = np.interp(actual_y[ramp], target_y[rising], t[rising])
        lag = float(np.median(t[ramp] - t_target))
        assert 0.07 < lag < 0.16, lag
        assert wait_until(lambda: abs(rx.getActualTCPPose()[1] - target_y[-1]) < 1e-3)  # settles on the hold


    def test_set_payload_changes_tcp_force_by_the_payload_gravity(self, server: FakeURProcess, rx: Any,
                                                                  ctrl: Any) -> None:
        mass, cog = 3.25, [0.01, -0.02, 0.08]
        assert ctrl.setPayload(mass, cog)
        assert wait_until(lambda: rx.getPayload() == mass)
        assert rx.getPayloadCog() == cog
        try:
            frozen_state(server, rx)
            raw, force, pose = (np.array(v) for v in (rx.getFtRawWrench(), rx.getActualTCPForce(), rx.getActualTCPPose()))
        finally:
            server.dashboard("fakeur thaw")
        expected = gravity_wrench(mass, cog, pin.exp3(pose[3:]))
        assert np.allclose(raw - force, expected, atol=1e-9)
        assert ctrl.setPayload(0.0, [0.0, 0.0, 0.0])
        assert wait_until(lambda: rx.getPayload() == 0.0)
        try:
            frozen_state(server, rx)
            assert rx.getFtRawWrench() == rx.getActualTCPForce()
        finally:
            server.dashboard("fakeur thaw")
        assert ctrl.setTargetPayload(1.5, [0.0, 0.0, 0.05], [0.01, 0.02, 0.03, 0.0, 0.0, 0.0])
        assert wait_until(lambda: rx.getPayload() == 1.5)
        assert rx.getPayloadInertia() == [0.01, 0.02, 0.03, 0.0, 0.0, 0.0]
        assert ctrl.zeroFtSensor()
        assert ctrl.setPayload(0.0, [0.0, 0.0, 0.0])


    # ------------------------------------------------------------------------------------------------ faults


    def test_watchdog_stops_the_program_when_kicks_stop(self, server: FakeURProcess, rx: Any, ctrl: Any) -> None:
        assert ctrl.setWatchdog(2.0)  # ≥ 2 Hz: 500 ms without a kick stops the program
        for _ in range(30):
            assert ctrl.kickWatchdog()
            time.sleep(0.01)
        assert ctrl.isProgramRunning() and rx.getRuntimeState() == 2
        assert wait_until(lambda: not ctrl.isProgramRunning(), timeout=5.0)
        assert wait_until(lambda: rx.getRuntimeState() == 1)
        assert "watchdog" in server.state()["program_stop_reason"]
        assert not ctrl.servoL(rx.getActualTCPPose(), 0.0, 0.0, 0.002, 0.1, 300)


    def test_protective_stop_is_reported_and_refuses_motion(self, server: FakeURProcess, rx: Any, ctrl: Any) -> None:
        pose = rx.getActualTCPPose()
        ctrl.triggerProtectiveStop()
        assert wait_until(lambda: rx.isProtectiveStopped())
        assert rx.getSafetyMode() == 3 and rx.getSafetyStatusBits() & (1 << 2)
        assert wait_until(lambda: rx.getRuntimeState() == 4)  # PAUSED
        assert not ctrl.servoL(pose, 0.0, 0.0, 0.002, 0.1, 300)
        assert not ctrl.moveL(pose, 0.25, 1.2)
        # Recovery as on the robot: unlock (at rest, and not before 5 s after the stop), then play.
        stopped = time.monotonic()
        assert server.dashboard("unlock protective stop").startswith("Cannot unlock protective stop until 5s")
        assert wait_until(lambda: server.dashboard("unlock protective stop") == "Protective stop releasing",
                          timeout=10.0, poll=0.1)
        assert time.monotonic() - stopped > 4.0  # the stand-in's clock is real time (less its own late ticks)
        assert server.dashboard("play") == "Starting program"
        assert wait_until(lambda: not rx.isProtectiveStopped() and rx.getRuntimeState() == 2)
        assert wait_until(lambda: ctrl.servoL(pose, 0.0, 0.0, 0.002, 0.1, 300), timeout=2.0)
        assert ctrl.servoStop()


    def test_killed_connection_is_detected(self, server: FakeURProcess, rx: Any, ctrl: Any) -> None:
        """Every connection reset and new ones refused for 2 s (a pulled cable): both interfaces notice."""
        assert rx.isConnected() and ctrl.isConnected()
        try:
            assert server.dashboard("fakeur drop 2").startswith("dropping")
            assert wait_until(lambda: not rx.isConnected(), timeout=3.0)
            assert wait_until(lambda: not ctrl.isConnected(), timeout=3.0)
            stale = rx.getTimestamp()
            time.sleep(0.05)
            assert rx.getTimestamp() == stale  # the getters keep the last values: isConnected() is the only sign
        finally:
            assert wait_until(lambda: _dashboard_reachable(server), timeout=10.0)


def test_scenario_faults_reach_the_wire(tmp_path: Path) -> None:
    """A scenario's protective stop, late packets and dropped connection, seen by the real client."""
    path = write_scenario(tmp_path / "faults.yaml", faults=[
        {"type": "late_cycles", "start_s": 0.5, "duration_s": 0.4, "magnitude": 0.006},
        {"type": "protective_stop", "start_s": 1.5},
        {"type": "disconnect", "start_s": 3.0},
    ])
    with FakeURProcess(path, host=HOST) as ur:
        rx = rtde_receive.RTDEReceiveInterface(HOST, 500.0)
        try:
            assert wait_until(lambda: rx.isProtectiveStopped(), timeout=10.0)
            assert rx.getTimestamp() >= 1.5 and rx.getSafetyMode() == 3
            assert ur.stats()["delayed_packets"] >= 100  # ≈ 0.4 s of 500 Hz packages held 6 ms each
            assert wait_until(lambda: not rx.isConnected(), timeout=10.0)
            assert rx.getTimestamp() < 3.1
        finally:
            rx.disconnect()
        log = ur.log_text()
    assert "late packets" in log and "connection lost" in log


class _CounterFakeUR(FakeURProcess):
    """The stand-in of ``tests/counter_fake_ur.py``: every field of tick n is n."""

    def command(self) -> list[str]:
        return [sys.executable, str(Path(__file__).with_name("counter_fake_ur.py")), self.host]


def test_rtde_robot_state_is_one_controller_cycle_at_500_hz() -> None:
    """3 s of ``RTDERobot.state()`` at 500 Hz against a stand-in whose every published field is its tick count:
    each state's pose, speed, wrenches, target and joints come from the package of its own timestamp (about ten
    separate getter calls used to straddle a package boundary one read in twenty)."""
    from control.robot.rtde import RTDERobot

    with _CounterFakeUR(host=HOST):
        robot = RTDERobot(HOST, rate_hz=500.0)
        try:
            torn, stamps = 0, set()
            for _ in range(1500):
                t0 = robot.init_period()
                st = robot.state()
                n = round(st.timestamp / 0.002)
                fields = np.concatenate([st.tcp_pose, st.tcp_speed, st.tcp_force, st.ft_raw_wrench,
                                         st.target_tcp_pose, st.q, st.qd])
                torn += int(not np.all(fields == n))
                stamps.add(n)
                robot.wait_period(t0)
        finally:
            robot.disconnect()
    assert len(stamps) > 500  # it really read a moving stream
    assert torn == 0, f"{torn} of 1500 states mixed two controller cycles"


# -------------------------------------------------------------------------------------- harness hygiene


def test_servers_always_release_the_ports(tmp_path: Path) -> None:
    assert wait_ports_free(HOST)
    with pytest.raises(ZeroDivisionError):
        with FakeURProcess(host=HOST):
            1 / 0
    assert ports_free(HOST)
    # In-process (threads), with the client in another process (ur_rtde's constructor holds the GIL).
    from control.config import load_scenario

    with FakeUR(load_scenario(), host=HOST, log=lambda msg: None) as ur:
        with pytest.raises(FakeURError, match="already running"):
            FakeUR(sim=ur.sim, host=HOST).start()  # the ports are taken
        code = (f"import rtde_receive; r = rtde_receive.RTDEReceiveInterface('{HOST}', 500.0); "
                "import time; time.sleep(0.2); print(r.getTimestamp(), r.getActualQ()[1]); r.disconnect()")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
        stamp, q1 = (float(x) for x in out.stdout.split()[-2:])
        assert stamp > 0.0 and q1 == float(ur.sim.q[1])
    assert ports_free(HOST)


# ------------------------------------------------------------------------- end to end: the project's CLIs


def _cli(*argv: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    module = {"ident": "ident.cli", "control": "control.cli"}[argv[0]]
    return subprocess.run([sys.executable, "-m", module, *argv[1:]], capture_output=True, text=True,
                          timeout=timeout, env=dict(os.environ, PYTHONUNBUFFERED="1"))


def _columns(path: Path, *names: str) -> list[np.ndarray]:
    import csv

    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    return [np.array([float(r[n]) for r in rows]) for n in names]


def _sweep_mass(path: Path) -> float:
    """Least-squares mass of a translation sweep along x from the momentum balance ∫F_x dt = −m·Δv_x + b·t
    (a pure translation, controller payload 0). The integral form needs no differentiation, so the uneven
    sampling of an RTDE loop on a loaded machine does not bias it."""
    t, vx, fx = _columns(path, "timestamp", "actual_TCP_speed_0", "actual_TCP_force_0")
    impulse = np.concatenate([[0.0], np.cumsum(0.5 * (fx[1:] + fx[:-1]) * np.diff(t))])
    mass, _bias = np.linalg.lstsq(np.column_stack([-(vx - vx[0]), t - t[0]]), impulse, rcond=None)[0]
    return float(mass)


def test_ident_sweep_over_loopback_matches_the_simulator(tmp_path: Path) -> None:
    """The default x sweep (no tuning flags: what a user gets) through ur_rtde and fake-ur, and on the
    in-process simulator: the same motion and the same mass from F = −m·a (the default scenario's mock-up is
    7.2 kg)."""
    from control.config import load_scenario

    sweep = ("--axis", "x", "--quiet")
    logs: list[str] = []
    assert wait_ports_free(HOST), "the loopback ports are taken: another stand-in is running"
    with FakeUR(load_scenario(), host=HOST, log=logs.append) as ur:
        over = _cli("ident", "sweep", "--robot", HOST, *sweep, "--out", str(tmp_path / "rtde.csv"))
        assert over.returncode == 0, over.stderr + "\n".join(logs)
        assert ur.script.commands_seen.get(24, 0) > 3000  # it really streamed servoL through the stand-in
    local = _cli("ident", "sweep", *sweep, "--out", str(tmp_path / "sim.csv"))
    assert local.returncode == 0, local.stderr
    meta = yaml.safe_load((tmp_path / "rtde.meta.yaml").read_text())
    assert meta["backend"]["backend"] == "rtde"
    m_rtde, m_sim = _sweep_mass(tmp_path / "rtde.csv"), _sweep_mass(tmp_path / "sim.csv")
    assert m_rtde == pytest.approx(7.2, rel=0.02) and m_rtde == pytest.approx(m_sim, rel=0.02)
    (x_rtde,), (x_sim,) = _columns(tmp_path / "rtde.csv", "actual_TCP_pose_0"), _columns(tmp_path / "sim.csv",
                                                                                         "actual_TCP_pose_0")
    assert np.ptp(x_rtde) == pytest.approx(np.ptp(x_sim), abs=2e-3)


class _ControlRun:
    """``control run --robot 127.0.0.1`` in a subprocess against an in-process stand-in."""

    def __init__(self, tmp_path: Path, scenario: str = "push_x.yaml", duration: float = 8.0,
                 rate: float = 125.0) -> None:
        from configs import SCENARIO_DIR
        from control.config import load_scenario

        self.log_path = tmp_path / "run.csv"
        self.lines: list[str] = []
        self.ur = FakeUR(load_scenario(SCENARIO_DIR / scenario), host=HOST, log=self.lines.append,
                         wait_for_client=True)
        # What a user types: no tuning flags (the overrun budget, the limits and the timing are the defaults).
        self.argv = [sys.executable, "-m", "control.cli", "run", "--robot", HOST, "--duration", f"{duration:g}",
                     "--rate", f"{rate:g}", "--quiet", "--log", str(self.log_path)]
        self.proc: subprocess.Popen[str] | None = None

    def __enter__(self) -> "_ControlRun":
        assert wait_ports_free(HOST), "the loopback ports are taken: another stand-in is running"
        self.ur.start()
        self.proc = subprocess.Popen(self.argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     env=dict(os.environ, PYTHONUNBUFFERED="1"))
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()
        self.ur.stop()

    def rows(self) -> int:
        try:
            return max(0, len(self.log_path.read_text().splitlines()) - 1)
        except OSError:
            return 0

    def running_after(self, rows: int) -> None:
        """Wait until the loop has logged ``rows`` rows; a run that ended before is a failure (or the known bug)."""
        assert self.proc is not None
        wait_until(lambda: self.rows() > rows or self.proc.poll() is not None, timeout=60.0)  # type: ignore[union-attr]
        if self.proc.poll() is not None:
            code, text, meta = self.wait()
            pytest.fail(f"control run ended (exit {code}) before the fault was injected: "
                        f"{meta.get('stop_reason')}\n{text}")

    def wait(self, timeout: float = 90.0) -> tuple[int, str, dict[str, Any]]:
        assert self.proc is not None
        out, err = self.proc.communicate(timeout=timeout)
        meta_path = self.log_path.with_name(self.log_path.stem + ".meta.yaml")
        meta = yaml.safe_load(meta_path.read_text()) if meta_path.exists() else {}
        return self.proc.returncode, out + err + "\n".join(self.lines), meta


def _run_over_loopback(tmp_path: Path, rate: float = 125.0) -> tuple[Path, dict[str, Any]]:
    """One ``control run --robot`` on its defaults over loopback, which must reach its duration (no retry)."""
    with _ControlRun(tmp_path, rate=rate) as run:
        code, text, meta = run.wait()
    assert code == 0, text
    assert meta["stop_reason"].startswith("duration")
    return run.log_path, meta


@pytest.fixture(scope="module")
def sim_push_x_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The in-process reference run of push_x (8 s, 125 Hz), once for the repeated loopback runs."""
    path = tmp_path_factory.mktemp("sim") / "sim.csv"
    local = _cli("control", "run", "--duration", "8", "--quiet", "--log", str(path))
    assert local.returncode == 0, local.stderr
    return path


@pytest.mark.parametrize("repeat", range(3))
def test_control_run_over_loopback_behaves_as_on_the_simulator(tmp_path: Path, sim_push_x_log: Path,
                                                               repeat: int) -> None:
    """push_x through ur_rtde and fake-ur on the user's defaults, three runs in a row, and in-process: the push is
    confirmed at the same robot time, the body gains the same speed over the shove (late periods caught up on
    the robot's clock), the robot follows it."""
    from configs import SCENARIO_DIR
    from control.config import load_scenario

    rtde_log, meta = _run_over_loopback(tmp_path)
    # The budget is per second (a loop that cannot keep its rate stops); over the whole run the late periods of a
    # healthy loop stay well under it on average (CI, quiet machine: 46 in 8 s against 31 per second).
    assert meta["stop_code"] == "duration", meta["stop_reason"]
    assert meta["summary"]["overruns"] / meta["duration_s"] < meta["safety"]["overrun_budget_per_s"] / 2
    (tmp_path / "sim.csv").symlink_to(sim_push_x_log)
    push = load_scenario(SCENARIO_DIR / "push_x.yaml").pushes[0]
    confirmed_at, speed_at_release = [], []
    for path in (rtde_log, tmp_path / "sim.csv"):
        t, vx, counter = _columns(path, "timestamp", "model_velocity_0", "force_counter")
        assert vx.min() < -0.03  # pushed along −X
        confirmed_at.append(float(t[np.argmax(counter == 8)]))
        speed_at_release.append(float(np.interp(push.start_s + push.duration_s, t, vx)))
    # Eq. 8 counts periods: 8 of them after the onset (64 ms), in both. The RTDE loop's samples have an arbitrary
    # phase to the onset (up to one 8 ms period later) and a few ms of jitter: within two periods.
    assert confirmed_at[0] == pytest.approx(confirmed_at[1], abs=0.0161)
    assert confirmed_at[1] == pytest.approx(push.start_s + 7 / 125.0, abs=1e-6)  # in-process: the 8th sample
    # Over the shove the body integrates the same impulse: a late period is caught up, not lost (before the
    # catch-up a loaded machine lost up to half of it). After the release the paper's pipeline keeps integrating
    # until the mock-up's reaction on the sensor falls under the deadband, which depends on the sample timing,
    # so the coast speed itself is not compared.
    assert speed_at_release[0] == pytest.approx(speed_at_release[1], rel=0.15)
    # The robot follows every servoL (a servoL lost to a watchdog kick in the same controller cycle left the robot
    # behind the model, then made it jump: rejected spikes, brake < 1).
    model_x, target_x, brake, spikes = _columns(rtde_log, "model_pose_0", "target_TCP_pose_0", "brake_factor",
                                                "spike_rejected")
    assert abs((target_x[-1] - target_x[0]) - (model_x[-1] - model_x[0])) < 0.005
    assert brake.min() == 1.0 and spikes.sum() == 0


def test_control_run_at_500_hz_over_loopback_on_its_defaults(tmp_path: Path) -> None:
    """``control run --robot --rate 500`` reaches its duration on its defaults; the push moves the body."""
    rtde_log, meta = _run_over_loopback(tmp_path, rate=500.0)
    assert meta["rate_hz"] == 500.0 and meta["summary"]["steps"] > 0.3 * 500 * 8
    (vx,) = _columns(rtde_log, "model_velocity_0")
    assert vx.min() < -0.03


def test_push_x_on_a_stand_in_started_before_the_run_calibrates(tmp_path: Path) -> None:
    """``control fake-ur --scenario push_x.yaml``, then ``control run --robot`` a few seconds later, as a user does:
    the scenario's push (6 s) counts from the client's start, so it lands after the bias calibration as in-process
    (started at once, the stand-in's push fell into the calibration: "force std 1.965 N, limit 0.6 N")."""
    from configs import SCENARIO_DIR

    with FakeURProcess(SCENARIO_DIR / "push_x.yaml", host=HOST):
        time.sleep(3.0)
        run = _cli("control", "run", "--robot", HOST, "--duration", "4", "--quiet", "--log", str(tmp_path / "r.csv"))
    meta = yaml.safe_load((tmp_path / "r.meta.yaml").read_text())
    assert run.returncode == 0, run.stderr
    assert meta["stop_reason"].startswith("duration") and meta["summary"]["contacts"] >= 1  # the push, after it


def test_control_run_notices_a_killed_connection_and_keeps_its_log(tmp_path: Path) -> None:
    with _ControlRun(tmp_path, duration=30.0) as run:
        run.running_after(150)
        with run.ur.lock:
            t_drop = float(run.ur.sim.time)
        run.ur.drop_connections(refuse_s=math.inf)
        dropped_at = time.monotonic()
        code, text, meta = run.wait(timeout=60.0)
        assert time.monotonic() - dropped_at < 10.0
    assert code == 3, text
    assert "connect" in meta["stop_reason"].lower(), meta["stop_reason"]
    from control.logs import read_log

    stamps = read_log(run.log_path).columns["timestamp"]
    assert len(stamps) > 150 and stamps[-1] == pytest.approx(t_drop, abs=0.1)


def test_control_run_protective_stop_mid_run_is_a_controlled_exit(tmp_path: Path) -> None:
    with _ControlRun(tmp_path, duration=30.0) as run:
        run.running_after(150)
        with run.ur.lock:
            run.ur.sim.trigger_protective_stop("test: protective stop mid-run")
        code, text, meta = run.wait()
    assert code == 3, text
    assert "protective" in meta["stop_reason"].lower(), meta["stop_reason"]
    assert run.rows() > 150
