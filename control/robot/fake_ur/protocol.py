"""RTDE wire format: message framing, the controller's field/type table, recipes.

Everything here is pure (no sockets held, no threads) so it can be unit-tested without ports. Facts are from
UR's RTDE guide and from watching ur_rtde 1.6.5 talk to a stand-in (``docs/how-it-works/fake-ur.md``):

* a message is ``uint16 size`` (header included) + ``uint8 type`` + body, big-endian;
* the client decodes outputs with its own built-in type table, which agrees with the controller's own types for
  every name ur_rtde asks for, so packing each field with the controller's type is exactly what it expects.
"""

from __future__ import annotations

import socket
import struct
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

# ----------------------------------------------------------------------------------------------- message types
REQUEST_PROTOCOL_VERSION = 86  # 'V'
GET_URCONTROL_VERSION = 118  # 'v'
TEXT_MESSAGE = 77  # 'M'
DATA_PACKAGE = 85  # 'U'
CONTROL_PACKAGE_SETUP_OUTPUTS = 79  # 'O'
CONTROL_PACKAGE_SETUP_INPUTS = 73  # 'I'
CONTROL_PACKAGE_START = 83  # 'S'
CONTROL_PACKAGE_PAUSE = 80  # 'P'

HEADER = struct.Struct(">HB")
HEADER_SIZE = HEADER.size
MAX_MESSAGE = 0xFFFF

NOT_FOUND = "NOT_FOUND"
IN_USE = "IN_USE"

# Controller version reported on 'v': e-Series 5.15 (major ≥ 4 makes ur_rtde stream at 500 Hz; ≥ 5.9 makes the
# receive interface ask for ft_raw_wrench and the payload fields).
CONTROLLER_VERSION = (5, 15, 0, 0)
POLYSCOPE_VERSION_LINE = "URSoftware 5.15.0.0 (loopback stand-in for the UR10e simulator)"

# ------------------------------------------------------------------------------------------------ type table
TYPE_FORMATS: dict[str, str] = {
    "BOOL": "?",
    "UINT8": "B",
    "UINT32": "I",
    "UINT64": "Q",
    "INT32": "i",
    "DOUBLE": "d",
    "VECTOR3D": "3d",
    "VECTOR6D": "6d",
    "VECTOR6INT32": "6i",
    "VECTOR6UINT32": "6I",
}
"""RTDE type name → struct format (big-endian is added when a recipe is compiled)."""

TYPE_SIZES: dict[str, int] = {"3d": 3, "6d": 6, "6i": 6, "6I": 6}
"""Formats that unpack to more than one value."""

N_REGISTERS = 48  # int and double registers 0–47 (24–47 are the "upper range")
BIT_REGISTER_RANGE = range(64, 128)  # individual bit registers; 0–63 go through the 32-bit bundles

_VECTOR6D_OUTPUTS = (
    "target_q", "target_qd", "target_qdd", "target_current", "target_moment", "actual_q", "actual_qd",
    "actual_current", "actual_current_window", "actual_current_as_torque", "joint_control_output",
    "actual_TCP_pose", "actual_TCP_speed", "actual_TCP_force", "target_TCP_pose", "target_TCP_speed",
    "joint_temperatures", "actual_joint_voltage", "ft_raw_wrench", "payload_inertia", "target_qdd",
)
_DOUBLE_OUTPUTS = (
    "timestamp", "actual_execution_time", "speed_scaling", "target_speed_fraction", "actual_momentum",
    "actual_main_voltage", "actual_robot_voltage", "actual_robot_current", "standard_analog_input0",
    "standard_analog_input1", "standard_analog_output0", "standard_analog_output1", "io_current",
    "euromap67_24V_voltage", "euromap67_24V_current", "tool_analog_input0", "tool_analog_input1",
    "tool_output_current", "tool_temperature", "tcp_force_scalar", "payload", "joint_position_deviation_ratio",
    "collision_detection_ratio", "time_scale_source", "speed_slider_fraction",
)
_UINT32_OUTPUTS = (
    "runtime_state", "robot_status_bits", "safety_status_bits", "analog_io_types", "euromap67_input_bits",
    "euromap67_output_bits", "tool_mode", "tool_analog_input_types", "output_bit_registers0_to_31",
    "output_bit_registers32_to_63", "input_bit_registers0_to_31", "input_bit_registers32_to_63",
    "script_control_line", "speed_slider_mask",
)
_UINT8_OUTPUTS = (
    "tool_output_mode", "tool_digital_output0_mode", "tool_digital_output1_mode", "standard_digital_output_mask",
    "standard_digital_output", "configurable_digital_output_mask", "configurable_digital_output",
    "tool_digital_output_mask", "tool_digital_output", "standard_analog_output_mask", "standard_analog_output_type",
)


def _build_output_types() -> dict[str, str]:
    table: dict[str, str] = {}
    table.update({n: "VECTOR6D" for n in _VECTOR6D_OUTPUTS})
    table.update({n: "DOUBLE" for n in _DOUBLE_OUTPUTS})
    table.update({n: "UINT32" for n in _UINT32_OUTPUTS})
    table.update({n: "UINT8" for n in _UINT8_OUTPUTS})
    table.update({
        "actual_digital_input_bits": "UINT64",
        "actual_digital_output_bits": "UINT64",
        "robot_mode": "INT32",
        "safety_mode": "INT32",
        "safety_status": "INT32",
        "tool_output_voltage": "INT32",
        "joint_mode": "VECTOR6INT32",
        "actual_tool_accelerometer": "VECTOR3D",
        "payload_cog": "VECTOR3D",
        "elbow_position": "VECTOR3D",
        "elbow_velocity": "VECTOR3D",
    })
    for i in range(N_REGISTERS):
        for io in ("input", "output"):
            table[f"{io}_int_register_{i}"] = "INT32"
            table[f"{io}_double_register_{i}"] = "DOUBLE"
    for i in BIT_REGISTER_RANGE:
        table[f"output_bit_register_{i}"] = "BOOL"
        table[f"input_bit_register_{i}"] = "BOOL"
    return table


OUTPUT_TYPES: dict[str, str] = _build_output_types()
"""Every name a UR e-Series controller (PolyScope 5.15) streams, with its RTDE type."""


def _build_input_types() -> dict[str, str]:
    table: dict[str, str] = {n: "UINT8" for n in _UINT8_OUTPUTS if n not in ("tool_output_mode",
                                                                              "tool_digital_output0_mode",
                                                                              "tool_digital_output1_mode")}
    table.update({
        "speed_slider_mask": "UINT32",
        "speed_slider_fraction": "DOUBLE",
        "standard_analog_output_0": "DOUBLE",
        "standard_analog_output_1": "DOUBLE",
        "input_bit_registers0_to_31": "UINT32",
        "input_bit_registers32_to_63": "UINT32",
        "external_force_torque": "VECTOR6D",
        "tool_digital_output_mode": "UINT8",
    })
    for i in range(N_REGISTERS):
        table[f"input_int_register_{i}"] = "INT32"
        table[f"input_double_register_{i}"] = "DOUBLE"
    for i in BIT_REGISTER_RANGE:
        table[f"input_bit_register_{i}"] = "BOOL"
    return table


INPUT_TYPES: dict[str, str] = _build_input_types()
"""Every name a UR e-Series controller accepts as an RTDE input, with its RTDE type."""


def output_type(name: str) -> str:
    """The controller's type for an output name, or ``NOT_FOUND`` when the real controller does not know it."""
    return OUTPUT_TYPES.get(name, NOT_FOUND)


def input_type(name: str) -> str:
    """The controller's type for an input name, or ``NOT_FOUND``."""
    return INPUT_TYPES.get(name, NOT_FOUND)


# --------------------------------------------------------------------------------------------------- framing


class ProtocolError(ConnectionError):
    """The peer sent something that is not RTDE (or closed the connection mid-message)."""


def pack_message(msg_type: int, body: bytes = b"") -> bytes:
    """One framed message."""
    size = HEADER_SIZE + len(body)
    if size > MAX_MESSAGE:
        raise ValueError(f"RTDE message of {size} bytes is over the 65535-byte limit")
    return HEADER.pack(size, msg_type) + body


def recv_exact(sock: socket.socket, n: int) -> bytes:
    """Read exactly ``n`` bytes, or raise :class:`ProtocolError` when the peer closes first."""
    chunks = []
    while n > 0:
        chunk = sock.recv(n)
        if not chunk:
            raise ProtocolError("connection closed by the peer")
        chunks.append(chunk)
        n -= len(chunk)
    return b"".join(chunks)


def read_message(sock: socket.socket) -> tuple[int, bytes]:
    """Block for one message; returns ``(type, body)``."""
    size, msg_type = HEADER.unpack(recv_exact(sock, HEADER_SIZE))
    if size < HEADER_SIZE:
        raise ProtocolError(f"RTDE header announces {size} bytes, less than the header itself")
    return msg_type, recv_exact(sock, size - HEADER_SIZE)


def split_names(text: bytes | str) -> list[str]:
    """A recipe's comma-separated names; ur_rtde ends the list with a comma, which is not a name."""
    if isinstance(text, bytes):
        text = text.decode("ascii", errors="replace")
    return [n.strip() for n in text.split(",") if n.strip()]


# --------------------------------------------------------------------------------------------------- recipes


@dataclass
class Recipe:
    """A negotiated output or input recipe: names in order, their types, a compiled struct for the fields."""

    recipe_id: int
    names: list[str]
    types: list[str]
    frequency: float = 0.0  # outputs only, Hz
    struct: struct.Struct = field(init=False)
    _widths: list[int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        fmts = [TYPE_FORMATS[t] for t in self.types]
        self.struct = struct.Struct(">B" + "".join(fmts))
        self._widths = [TYPE_SIZES.get(f, 1) for f in fmts]

    @property
    def valid(self) -> bool:
        """False when a name was NOT_FOUND or IN_USE (the real controller then refuses the recipe)."""
        return all(t in TYPE_FORMATS for t in self.types)

    def pack(self, values: Sequence[Any]) -> bytes:
        """A data package body: recipe id then each field (vectors as sequences)."""
        flat: list[Any] = [self.recipe_id]
        for width, value in zip(self._widths, values):
            if width == 1:
                flat.append(value)
            else:
                flat.extend(value)
        return self.struct.pack(*flat)

    def unpack(self, body: bytes) -> dict[str, Any]:
        """Fields of a data package body (recipe id included in ``body``) by name; vectors as tuples."""
        flat = self.struct.unpack(body)
        out: dict[str, Any] = {}
        i = 1
        for name, width in zip(self.names, self._widths):
            out[name] = flat[i] if width == 1 else flat[i:i + width]
            i += width
        return out

    def reply(self) -> bytes:
        """Body of the setup reply: recipe id + comma-separated types."""
        return bytes([self.recipe_id]) + ",".join(self.types).encode("ascii")


def make_output_recipe(recipe_id: int, names: Iterable[str], frequency: float) -> Recipe:
    """An output recipe; unknown names get the type ``NOT_FOUND`` (check :attr:`Recipe.valid`)."""
    names = list(names)
    types = [output_type(n) for n in names]
    if any(t not in TYPE_FORMATS for t in types):
        return _invalid_recipe(names, types, frequency)
    return Recipe(recipe_id, names, types, frequency)


def _invalid_recipe(names: list[str], types: list[str], frequency: float = 0.0) -> Recipe:
    """A refused recipe (id 0, as the controller answers) that can still report its types."""
    recipe = Recipe.__new__(Recipe)
    recipe.recipe_id, recipe.names, recipe.types, recipe.frequency = 0, names, types, frequency
    return recipe


def make_input_recipe(recipe_id: int, names: Iterable[str], in_use: set[str] | frozenset[str] = frozenset()) -> Recipe:
    """An input recipe; unknown names get ``NOT_FOUND``, names held by another client get ``IN_USE``."""
    names = list(names)
    types = [IN_USE if n in in_use else input_type(n) for n in names]
    if any(t not in TYPE_FORMATS for t in types):
        return _invalid_recipe(names, types)
    return Recipe(recipe_id, names, types)


def pack_text_message(text: str, source: str = "fake-ur", level: int = 1) -> bytes:
    """A protocol-2 text message ('M'): message length + text, source length + source, warning level."""
    msg = text.encode("utf-8")[:255]
    src = source.encode("ascii")[:255]
    return pack_message(TEXT_MESSAGE, bytes([len(msg)]) + msg + bytes([len(src)]) + src + bytes([level]))
