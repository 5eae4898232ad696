"""The fake UR controller's answers to complete requests, per port: RTDE messages (protocol version, controller
version, output and input recipes, start and pause, input data packages), dashboard lines and uploaded scripts.

The I/O thread of :class:`control.robot.fake_ur.server.FakeUR` reads the bytes and hands each connection's buffer
here; the answers are written back to the connection's buffered socket. RTDE input names are owned by one client
at a time, as on the real controller (a second recipe naming an owned input gets ``IN_USE``).
"""

from __future__ import annotations

import math
import struct
import time
from typing import Any

from control.robot.fake_ur import dashboard, protocol as P
from control.robot.fake_ur.connections import DashboardConn, RTDEConn, ScriptConn
from control.robot.fake_ur.script import classify


class PortRequests:
    """The requests of the controller ``ur`` (a :class:`~control.robot.fake_ur.server.FakeUR`: its ``lock``,
    ``registers``, ``script``, ``rate_hz``, output ``getter`` and ``log``)."""

    def __init__(self, ur: Any) -> None:
        self.ur = ur
        self._input_owners: dict[str, RTDEConn] = {}

    # ---------------------------------------------------------------------------------------------- RTDE
    def rtde_messages(self, conn: RTDEConn) -> None:
        """Every complete message in ``conn``'s buffer (header: size, type), answered in order."""
        buf = conn.inbuf
        while len(buf) >= P.HEADER_SIZE:
            size, msg_type = P.HEADER.unpack_from(buf)
            if size < P.HEADER_SIZE:
                raise P.ProtocolError(f"message size {size}")
            if len(buf) < size:
                return
            body = bytes(buf[P.HEADER_SIZE:size])
            del buf[:size]
            self._rtde_message(conn, msg_type, body)

    def release_inputs(self, conn: RTDEConn) -> None:
        """The inputs ``conn`` owned are free again (it closed)."""
        with self.ur.lock:
            for name in conn.owned_inputs:
                if self._input_owners.get(name) is conn:
                    del self._input_owners[name]

    def _rtde_message(self, conn: RTDEConn, msg_type: int, body: bytes) -> None:
        if msg_type == P.DATA_PACKAGE:
            recipe = conn.inputs.get(body[0]) if body else None
            if recipe is None or len(body) != recipe.struct.size:
                return  # the real controller ignores packages for unknown recipes
            fields = recipe.unpack(body)
            now = time.monotonic()
            with self.ur.lock:
                self.ur.registers.write(fields, now)
            return
        if msg_type == P.REQUEST_PROTOCOL_VERSION:
            version = struct.unpack(">H", body[:2])[0] if len(body) >= 2 else 0
            ok = version in (1, 2)
            if ok:
                conn.protocol_version = version
            conn.send(P.pack_message(msg_type, bytes([1 if ok else 0])))
        elif msg_type == P.GET_URCONTROL_VERSION:
            conn.send(P.pack_message(msg_type, struct.pack(">IIII", *P.CONTROLLER_VERSION)))
        elif msg_type == P.CONTROL_PACKAGE_SETUP_OUTPUTS:
            conn.send(P.pack_message(msg_type, self._setup_outputs(conn, body)))
        elif msg_type == P.CONTROL_PACKAGE_SETUP_INPUTS:
            conn.send(P.pack_message(msg_type, self._setup_inputs(conn, body)))
        elif msg_type == P.CONTROL_PACKAGE_START:
            ok = conn.output is not None or bool(conn.inputs)
            conn.started = ok
            if ok and self.ur.wait_for_client:
                self.ur.wait_for_client = False
                self.ur.log("first RTDE client started: the simulator runs")
            conn.send(P.pack_message(msg_type, bytes([1 if ok else 0])))
        elif msg_type == P.CONTROL_PACKAGE_PAUSE:
            conn.started = False
            conn.send(P.pack_message(msg_type, bytes([1])))
        elif msg_type == P.TEXT_MESSAGE:
            pass
        else:
            self.ur.log(f"RTDE message type {msg_type} not understood; ignored")

    def _setup_outputs(self, conn: RTDEConn, body: bytes) -> bytes:
        """An output recipe at a frequency (protocol 2; 125 Hz in protocol 1) of at most the controller rate."""
        rate_hz = self.ur.rate_hz
        if conn.protocol_version >= 2:
            frequency = struct.unpack(">d", body[:8])[0]
            names = P.split_names(body[8:])
        else:
            frequency, names = 125.0, P.split_names(body)
        recipe = P.make_output_recipe(1, names, frequency)
        if recipe.valid:
            if not (0.0 < frequency <= rate_hz) or not math.isfinite(frequency):
                recipe = P._invalid_recipe(names, recipe.types, frequency)
                self.ur.log(f"output setup at {frequency:g} Hz refused (1–{rate_hz:g} Hz)")
            else:
                conn.getters = [self.ur.getter(n) for n in names]
                conn.output = recipe
                conn.decimation = max(1, int(round(rate_hz / frequency)))
        else:
            missing = [n for n, t in zip(names, recipe.types) if t == P.NOT_FOUND]
            self.ur.log(f"output setup: unknown names {missing} (NOT_FOUND)")
        return recipe.reply()

    def _setup_inputs(self, conn: RTDEConn, body: bytes) -> bytes:
        names = P.split_names(body)
        with self.ur.lock:
            in_use = {n for n in names if self._input_owners.get(n, conn) is not conn}
            recipe = P.make_input_recipe(len(conn.inputs) + 1, names, in_use)
            if recipe.valid:
                conn.inputs[recipe.recipe_id] = recipe
                for n in names:
                    self._input_owners[n] = conn
                    conn.owned_inputs.add(n)
        if not recipe.valid:
            bad = [f"{n} ({t})" for n, t in zip(names, recipe.types) if t in (P.NOT_FOUND, P.IN_USE)]
            self.ur.log(f"input setup refused: {', '.join(bad)}")
        return recipe.reply()

    # ------------------------------------------------------------------------------------ dashboard, script
    def dashboard_lines(self, conn: DashboardConn) -> bool:
        """Every complete line answered (:func:`control.robot.fake_ur.dashboard.answer`); False after ``quit``
        or ``shutdown``: the caller closes the connection."""
        while b"\n" in conn.inbuf:
            line, _, rest = bytes(conn.inbuf).partition(b"\n")
            conn.inbuf[:] = rest
            request = line.decode("utf-8", errors="replace").strip("\r ")
            if not request:
                continue
            with self.ur.lock:
                reply = dashboard.answer(request, self.ur)
            conn.send((reply + "\n").encode())
            if self.ur.verbose:
                self.ur.log(f"dashboard: {request!r} → {reply!r}")
            if request.lower() in ("quit", "shutdown"):
                return False
        return True

    def program_received(self, conn: ScriptConn) -> None:
        """An uploaded script, complete (quiet for :data:`~control.robot.fake_ur.script.QUIET_S` or closed): ur_rtde's
        control script is run by the register loop; any other program stops it and is not interpreted."""
        program = conn.inbuf.decode("utf-8", errors="replace")
        conn.inbuf.clear()
        conn.deadline = None
        kind = classify(program)
        with self.ur.lock:
            if kind == "control":
                self.ur.script.load(program, time.monotonic())
                if self.ur.verbose:
                    self.ur.log(f"control script received ({len(program.splitlines())} lines)")
            elif kind == "program":
                self.ur.script.stop("replaced by another program (not interpreted by the stand-in)")
                self.ur.log("a URScript program other than ur_rtde's control script was sent; it is not interpreted")
            else:
                self.ur.log(f"URScript {kind} ignored: {program.strip()[:60]!r}")
