"""The robot-path commands against the stand-in's faults and against signals in each phase: one case, run and timed.

For ``tests/test_fault_matrix.py`` (a chosen subset) and ``benchmarks/fault_matrix.py`` (all of it). A case starts
one command as a subprocess against a running :class:`~control.robot.fake_ur.harness.FakeURProcess`, waits for a
phase seen on the stand-in's own counters (a new RTDE client, a moveJ, the arm at rest after it, servoL commands,
the servoStop of the command's own end), injects its fault or signal, and measures the wall-clock time from the
injection to the command's exit. Afterwards the stand-in is put back (thaw, restore, unlock, restart after a kill).

Faults are injected in the loop (the motion); signals in every phase. What each case must end with
(:attr:`Case.expected_exit`): a fault in motion exit 3, a signal before or in motion 130, a signal while the command
stops on its own its own exit (0: the signal is only counted), a second client exit 2 with the first unharmed.

I/O: processes, the stand-in's dashboard socket, files in the case's folder.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from control.exit_codes import EXIT_BAD_INPUT, EXIT_FAULT, EXIT_INTERRUPTED
from control.robot.fake_ur.harness import FakeURProcess

PHASES = ("connect", "start move", "calibration", "loop", "stop")
FAULTS = ("freeze", "drop", "kill", "protective stop", "second client")
SIGNALS = ("SIGINT", "SIGINT twice", "SIGTERM")
COMMAND_NAMES = ("control run", "ident sweep", "ident sweep --static", "ident excite", "control characterize")
SECOND_SIGNAL_S = 0.05
"""Gap between the two Ctrl-C of "SIGINT twice" (s)."""
POLL_S = 0.005


def excitation_file(path: Path, periods: int = 1) -> Path:
    """A short excitation (``periods`` of 3 s, two harmonics along x, at rest at both ends: ``b_2 = −b_1/2``), written
    without the optimiser so a case does not spend its design time."""
    import numpy as np

    from control.config import DEFAULT_ROBOT, load_robot_limits
    from ident.excitation_file import save_excitation
    from trajectories.fourier import ExcitationTrajectory
    from trajectories.ur10e import UR10eModel

    limits = load_robot_limits(DEFAULT_ROBOT)
    coefficients = np.zeros((6, 4))
    coefficients[0, 2:] = [0.02, -0.01]  # b_1, b_2 (m/s) of x
    trajectory = ExcitationTrajectory(UR10eModel().fk_pose(limits.home_q), 3.0, periods, coefficients,
                                      start_q=limits.home_q)
    return save_excitation(trajectory, path)


def command_line(name: str, host: str, folder: Path, tag: str = "", long: bool = False) -> tuple[list[str], Path]:
    """``(argv, log)`` of a short run of command ``name`` against ``host``, writing into ``folder``; ``long``:
    one that outlasts a second client's start (its imports take seconds on a loaded machine)."""
    exe = [sys.executable, "-m"]
    length = "60" if long else "3"
    log = folder / f"{name.replace(' ', '_').replace('--', '')}{tag}.csv"
    if name == "control run":
        return exe + ["control.cli", "run", "--robot", host, "--log", str(log), "--quiet", "--duration", length], log
    if name == "ident sweep":
        return exe + ["ident.cli", "sweep", "--robot", host, "--axis", "x", "--amplitude", "20", "--duration", length,
                      "--settle", "1", "--out", str(log), "--quiet"], log
    if name == "ident sweep --static":
        return exe + ["ident.cli", "sweep", "--static", "--poses", "20" if long else "3", "--robot", host,
                      "--settle", "1", "--out", str(log), "--quiet"], log
    if name == "ident excite":
        trajectory = folder / f"excitation-{length}.yaml"
        if not trajectory.exists():
            excitation_file(trajectory, periods=8 if long else 1)
        return exe + ["ident.cli", "excite", "--robot", host, "--trajectory", str(trajectory), "--settle", "1",
                      "--out", str(log), "--quiet"], log
    if name == "control characterize":
        logs = folder / f"characterize{tag}"
        return exe + ["control.cli", "characterize", "--robot", host, "--axes", "x", "--periods", "12" if long else "1",
                      "--log-dir", str(logs), "--out", str(folder / f"robot{tag}.yaml"), "--quiet"], \
            logs / "characterize-x.csv"
    raise ValueError(f"unknown command {name!r}")


@dataclass(frozen=True)
class Case:
    """``command`` with ``inject`` (a fault or a signal) in ``phase``."""

    command: str
    inject: str
    phase: str = "loop"

    @property
    def name(self) -> str:
        return f"{self.command} / {self.inject} / {self.phase}"

    @property
    def expected_exit(self) -> int:
        if self.inject == "second client":
            return EXIT_BAD_INPUT  # the second one's; the first must end as if nothing happened
        if self.inject in FAULTS:
            return EXIT_FAULT
        return 0 if self.phase == "stop" else EXIT_INTERRUPTED


def all_cases() -> list[Case]:
    """Every command × (every fault in the loop, every signal in every phase)."""
    return [Case(c, f) for c in COMMAND_NAMES for f in FAULTS] + \
        [Case(c, s, p) for c in COMMAND_NAMES for s in SIGNALS for p in PHASES]


@dataclass
class Outcome:
    """What a case ended with; ``fault_to_exit_s`` from the injection to the exit (wall clock)."""

    case: Case
    exit_code: int | None
    stderr: str
    fault_to_exit_s: float | None
    log: Path
    reached: bool  # the phase was seen and the fault or signal injected
    first: dict[str, Any] = field(default_factory=dict)  # second client: how the first run ended

    @property
    def first_line(self) -> str:
        lines = [ln for ln in self.stderr.splitlines() if ln.strip()]
        return lines[0] if lines else ""

    @property
    def last_line(self) -> str:
        """The command's closing line (its summary's first line for control run, whose details are indented)."""
        lines = [ln for ln in self.stderr.splitlines() if ln.strip() and not ln.startswith(" ")]
        return lines[-1] if lines else ""


class Dashboard:
    """One kept connection to the stand-in's dashboard (each new one would be counted as a connection)."""

    def __init__(self, host: str) -> None:
        self.host = host
        self._sock: socket.socket | None = None
        self._reader: Any = None

    def ask(self, request: str) -> str:
        for attempt in range(2):
            try:
                if self._sock is None:
                    self._sock = socket.create_connection((self.host, 29999), timeout=2.0)
                    self._reader = self._sock.makefile("rb")
                    self._reader.readline()
                self._sock.sendall((request + "\n").encode())
                line = self._reader.readline()
                if not line:
                    raise ConnectionError("closed")
                return line.decode(errors="replace").strip()
            except OSError:
                self.close()
                if attempt:
                    raise
        raise ConnectionError("unreachable")  # pragma: no cover

    def stats(self) -> dict[str, Any]:
        answer: dict[str, Any] = json.loads(self.ask("fakeur stats"))
        return answer

    def close(self) -> None:
        if self._sock is not None:
            try:
                self._sock.close()
            except OSError:
                pass
        self._sock = self._reader = None


def _count(stats: dict[str, Any], command_id: int) -> int:
    return int(stats.get("commands", {}).get(str(command_id), 0))


def _wait_phase(phase: str, dash: Dashboard, proc: subprocess.Popen[bytes], timeout: float) -> bool:
    """Block until ``phase`` has begun (stand-in counters); False when the command exited first or on timeout."""
    base = dash.stats()
    base_move, base_servo, base_stop = _count(base, 1), _count(base, 24), _count(base, 16)
    deadline = time.monotonic() + timeout
    moved_at: float | None = None
    while time.monotonic() < deadline and proc.poll() is None:
        st = dash.stats()
        if phase == "connect" and st["rtde_clients"] > base["rtde_clients"]:
            return True
        if phase == "start move" and _count(st, 1) > base_move:
            return True
        if phase == "calibration":
            if moved_at is None and _count(st, 1) > base_move:
                moved_at = time.monotonic()
            if moved_at is not None:
                state = json.loads(dash.ask("fakeur state"))
                if max(abs(v) for v in state["qd"]) < 1e-3 and time.monotonic() - moved_at > 0.1:
                    return True
        if phase == "loop" and (_count(st, 24) > base_servo + 50 or _count(st, 1) > base_move + 1):
            return True  # servoL streaming, or (static poses) the moveJ to the first pose
        if phase == "stop" and _count(st, 16) > base_stop:
            return True
        time.sleep(POLL_S)
    return False


def _inject(case: Case, ur: FakeURProcess, dash: Dashboard, proc: subprocess.Popen[bytes],
            second: Callable[[], subprocess.Popen[bytes]]) -> subprocess.Popen[bytes] | None:
    what = case.inject
    if what == "freeze":
        dash.ask("fakeur freeze")
    elif what == "drop":
        dash.ask("fakeur drop 1")
    elif what == "kill":
        assert ur.proc is not None
        ur.proc.kill()
    elif what == "protective stop":
        dash.ask("fakeur protective_stop")
    elif what == "second client":
        return second()
    else:
        proc.send_signal(signal.SIGTERM if what == "SIGTERM" else signal.SIGINT)
        if what == "SIGINT twice":
            time.sleep(SECOND_SIGNAL_S)
            proc.send_signal(signal.SIGINT)
    return None


def _recover(case: Case, ur: FakeURProcess, dash: Dashboard) -> None:
    """Put the stand-in back for the next case."""
    dash.close()
    if case.inject == "kill":
        ur.stop()
        ur.start()
        return
    if case.inject == "drop":
        time.sleep(1.1)
    if case.inject == "freeze":
        dash.ask("fakeur thaw")
    if case.inject == "protective stop":
        deadline = time.monotonic() + 10.0
        while dash.ask("fakeur unlock") != "unlocked" and time.monotonic() < deadline:
            time.sleep(0.1)
    dash.ask("stop")  # no control script left running from this case
    dash.close()


def run_case(case: Case, ur: FakeURProcess, folder: Path, timeout: float = 90.0) -> Outcome:
    """Run ``case`` against the running stand-in ``ur``; see the module docstring."""
    folder.mkdir(parents=True, exist_ok=True)
    argv, log = command_line(case.command, ur.host, folder, long=case.inject == "second client")
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    dash = Dashboard(ur.host)
    dash.stats()  # connected before the command starts
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    ended = threading.Event()
    exit_time = [0.0]
    err_chunks: list[bytes] = []

    def reap() -> None:
        assert proc.stderr is not None
        err_chunks.append(proc.stderr.read())
        proc.wait()
        exit_time[0] = time.monotonic()
        ended.set()

    threading.Thread(target=reap, daemon=True).start()
    first: dict[str, Any] = {}

    def second() -> subprocess.Popen[bytes]:
        argv2, log2 = command_line(case.command, ur.host, folder, tag="-second")
        first["second_log"] = log2
        return subprocess.Popen(argv2, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)

    injected_at: float | None = None
    other: subprocess.Popen[bytes] | None = None
    try:
        reached = _wait_phase(case.phase, dash, proc, timeout)
        if reached:
            injected_at = time.monotonic()
            other = _inject(case, ur, dash, proc, second)
        if other is not None:  # the second client's outcome is the case's; the first then stops on Ctrl-C
            out2, err2 = other.communicate(timeout=timeout)
            first["exit_before_signal"] = proc.poll()
            proc.send_signal(signal.SIGINT)
            ended.wait(timeout)
            first["exit_code"] = proc.returncode
            first["stderr"] = b"".join(err_chunks).decode(errors="replace")
            first["log"] = log
            return Outcome(case, other.returncode, err2.decode(errors="replace"), None,
                           first["second_log"], reached, first)
        if not ended.wait(timeout):
            proc.kill()
            ended.wait(10.0)
        stderr = b"".join(err_chunks).decode(errors="replace")
        took = exit_time[0] - injected_at if injected_at is not None else None
        return Outcome(case, proc.returncode, stderr, took, log, reached)
    finally:
        if proc.poll() is None:
            proc.kill()
        _recover(case, ur, dash)
