"""Before ur_rtde connects: is a controller there, is it free, and does its data advance? (network I/O, RTDE port).

Why not let ur_rtde find out: its Python constructors hold the GIL while they wait for the controller (measured:
no other Python thread ran during a 5.5 s ``RTDEControlInterface`` against a frozen stand-in), so a Ctrl-C there
is acted on only when they give up; and against a controller that another client already drives, its control
interface replaces or stops that client's script before its input recipe is refused (the first run then stopped in
2 of 4 tries), with a message about the EtherNet/IP adapter. This probe is plain Python sockets with timeouts
(interruptible at any moment), on the RTDE port only:

1. connect to 30004 and ask for protocol version 2;
2. set up an input recipe of ``input_int_register_0``, the command register of ur_rtde's control script: the
   controller answers ``IN_USE`` when another RTDE client holds it (that client drives the robot);
3. set up an output recipe of ``timestamp`` at 125 Hz, start it and wait up to :data:`FRESH_S` for the timestamp
   to advance (a controller whose stream is frozen would hold every command that waits for its script);
4. close (the controller releases the input register with the connection).

Wire format: :mod:`control.robot.fake_ur.protocol` (the RTDE guide's framing, shared with the stand-in).
"""

from __future__ import annotations

import socket
import struct
import time

from control.robot.fake_ur import protocol as P
from control.robot.interface import RobotError

RTDE_PORT = 30004
CONNECT_TIMEOUT_S = 2.0
"""Longest wait for the TCP connection and for each answer (s): a controller on the network answers in ms."""
FRESH_S = 0.5
"""Longest wait for the controller's timestamp to advance (s): 250 of its 2 ms cycles."""
COMMAND_REGISTER = "input_int_register_0"
PROBE_FREQUENCY_HZ = 125.0


def _ask(sock: socket.socket, msg_type: int, body: bytes) -> bytes:
    """Send one request and return the body of its answer (text messages in between are skipped)."""
    sock.sendall(P.pack_message(msg_type, body))
    while True:
        got, reply = P.read_message(sock)
        if got == msg_type:
            return reply
        if got not in (P.TEXT_MESSAGE, P.DATA_PACKAGE):
            raise P.ProtocolError(f"answer of type {got} to a request of type {msg_type}")


def probe(host: str) -> None:
    """Raise :class:`RobotError` (one sentence: what, and how to fix) unless ``host`` serves RTDE, its command
    register is free and its timestamp advances. See the module docstring."""
    where = f"the UR controller at {host}"
    try:
        sock = socket.create_connection((host, RTDE_PORT), timeout=CONNECT_TIMEOUT_S)
    except socket.timeout:
        raise RobotError(f"cannot connect to {where}: no answer on port {RTDE_PORT} within "
                         f"{CONNECT_TIMEOUT_S:g} s (check the address and the network)") from None
    except OSError as exc:
        raise RobotError(f"cannot connect to {where}: {exc.strerror or exc} on port {RTDE_PORT} (check the address, "
                         "that the robot is on and in remote control)") from None
    try:
        with sock:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            if not _ask(sock, P.REQUEST_PROTOCOL_VERSION, struct.pack(">H", 2))[:1] == b"\x01":
                raise RobotError(f"{where} refuses RTDE protocol version 2 (a UR controller older than CB3 3.5?)")
            types = P.split_names(_ask(sock, P.CONTROL_PACKAGE_SETUP_INPUTS, COMMAND_REGISTER.encode())[1:])
            if P.IN_USE in types:
                # A running client holds the register; so does an enabled EtherNet/IP or PROFINET adapter, which
                # ur_rtde's own text names alone.
                raise RobotError(f"{where} is already driven by another client (its command register "
                                 f"{COMMAND_REGISTER} is in use): stop that client first, then run this again (with "
                                 "no other client, an EtherNet/IP or PROFINET adapter enabled in the installation "
                                 "holds it: disable the adapter)")
            reply = _ask(sock, P.CONTROL_PACKAGE_SETUP_OUTPUTS,
                         struct.pack(">d", PROBE_FREQUENCY_HZ) + b"timestamp")
            if not reply[:1] or reply[0] == 0:
                raise RobotError(f"{where} refuses an output recipe of its timestamp: is it a UR controller?")
            recipe = P.Recipe(reply[0], ["timestamp"], ["DOUBLE"])
            if _ask(sock, P.CONTROL_PACKAGE_START, b"")[:1] != b"\x01":
                raise RobotError(f"{where} refuses to start an RTDE stream")
            first: float | None = None
            deadline = time.monotonic() + FRESH_S
            while time.monotonic() < deadline:
                got, body = P.read_message(sock)
                if got != P.DATA_PACKAGE or body[:1] != bytes([recipe.recipe_id]):
                    continue
                stamp = float(recipe.unpack(body)["timestamp"])
                if first is None:
                    first = stamp
                elif stamp > first:
                    return
            raise RobotError(f"{where} streams data whose timestamp does not advance (frozen at "
                             f"{first if first is not None else float('nan'):.3f} s for {FRESH_S:g} s): the "
                             "controller or its network is stalled; check it, then run this again")
    except socket.timeout:
        raise RobotError(f"{where} stopped answering on port {RTDE_PORT} (nothing within {CONNECT_TIMEOUT_S:g} s): "
                         "check the controller and the network") from None
    except (P.ProtocolError, OSError) as exc:
        raise RobotError(f"{where} broke the RTDE handshake ({exc}): is it a UR controller?") from None
