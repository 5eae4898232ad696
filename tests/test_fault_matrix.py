"""Every robot-path command against ``control fake-ur``'s faults and against signals in each phase, over the real
ur_rtde client (marked ``loopback``: UR's fixed ports on a loopback address of this process's own).

A subset of :func:`control.robot.fake_ur.fault_cases.all_cases`, ten cases: each fault once, each phase and each
signal at least once, each command twice (``benchmarks/fault_matrix.py`` runs all 100 and times them). Each case
asserts its exit code, that every stderr line is the command's own (none of ur_rtde's), what its last line says
happened, and that the log it wrote loads with the end it had (or that none was written). No timing is asserted:
a command that hangs is killed by the case's timeout and fails on its exit code.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Iterator

import pytest
import yaml

from control.exit_codes import EXIT_FAULT, EXIT_INTERRUPTED
from control.logs import meta_path, read_log
from control.robot.fake_ur.fault_cases import FAULTS, PHASES, SIGNALS, Case, Outcome, run_case
from control.robot.fake_ur.harness import FakeURProcess

pytestmark = pytest.mark.loopback

HOST = f"127.0.0.{2 + (os.getpid() + 101) % 250}"

CASES = [
    Case("control run", "kill"),
    Case("control characterize", "freeze"),
    Case("ident sweep --static", "protective stop"),
    Case("ident excite", "drop"),
    Case("ident sweep", "second client"),
    Case("control run", "SIGINT", "connect"),
    Case("ident sweep --static", "SIGINT twice", "start move"),
    Case("control characterize", "SIGTERM", "calibration"),
    Case("ident excite", "SIGINT", "loop"),
    Case("ident sweep", "SIGINT twice", "stop"),
]
assert {c.inject for c in CASES} == set(FAULTS) | set(SIGNALS) and {c.phase for c in CASES} == set(PHASES)

SAYS = {
    "freeze": r"data stopped|did not update",
    "drop": r"connection .*lost|data stopped",
    "kill": r"connection .*lost|data stopped",
    "protective stop": r"protective stop",
    "second client": r"already driven by another client",
    "SIGINT": r"interrupted by Ctrl-C \(SIGINT\)",
    "SIGINT twice": r"interrupted by Ctrl-C \(SIGINT\)",
    "SIGTERM": r"terminated by SIGTERM",
}
"""What the command's last line says, per injected fault or signal (a signal in the stop phase: nothing)."""


@pytest.fixture(scope="module")
def fake_ur() -> Iterator[FakeURProcess]:
    with FakeURProcess(host=HOST) as ur:
        yield ur


def _prog(case: Case) -> str:
    return case.command.replace(" --static", "")


def _assert_log(out: Outcome, status: str) -> None:
    """The sidecar ended with ``status``; the log loads with every row the sidecar counts (a recording stopped
    before its first row is its header alone)."""
    meta = yaml.safe_load(meta_path(out.log).read_text(encoding="utf-8"))
    assert meta["status"] == status, meta.get("stop_reason")
    if meta["samples"] == 0:
        assert len(out.log.read_text(encoding="utf-8").splitlines()) == 1
        return
    log = read_log(out.log)
    assert log.dropped_rows == 0 and meta["samples"] == len(log)


def _ours(case: Case, stderr: str) -> bool:
    """Every line on stderr is the command's own: its name first, or the indented details of its summary (and
    ``control run``'s summary line); none of ur_rtde's."""
    prog = _prog(case)
    return all(ln.startswith((f"{prog}:", " ", "stopped:")) for ln in stderr.splitlines() if ln.strip())


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_fault_or_signal_ends_the_command_as_it_should(case: Case, fake_ur: FakeURProcess, tmp_path: Path) -> None:
    out = run_case(case, fake_ur, tmp_path, timeout=60.0)
    assert out.reached, f"{case.phase} never began: {out.stderr}"
    assert out.exit_code == case.expected_exit, out.stderr
    assert _ours(case, out.stderr) and "Traceback" not in out.stderr, out.stderr
    if case.phase == "stop":  # the signal came while the command stopped on its own: counted, the run completed
        _assert_log(out, "completed")
        return
    assert out.first_line.startswith(f"{_prog(case)}:"), out.stderr
    assert re.search(SAYS[case.inject], out.last_line), out.stderr
    if case.inject == "second client":
        # ur_rtde's own refusal ("One of the RTDE input registers are already in use! ...") never reaches the
        # user: ours says the controller is driven, before anything is written.
        assert "input registers are already in use" not in out.stderr and not out.log.exists()
        # The first run was not disturbed: still running when the second gave up, then stopped by our Ctrl-C.
        assert out.first["exit_before_signal"] is None and out.first["exit_code"] == EXIT_INTERRUPTED
        first_meta = yaml.safe_load(meta_path(out.first["log"]).read_text(encoding="utf-8"))
        assert first_meta["status"] == "interrupted"
        return
    if case.phase == "connect":  # nothing moved, so no log exists
        assert not out.log.exists() and not meta_path(out.log).exists()
        return
    if out.exit_code == EXIT_FAULT:
        _assert_log(out, "stopped on fault")
    elif case.command == "control run" and case.phase in ("start move", "calibration"):
        assert not out.log.exists()  # control run's log begins with the loop
    else:
        assert out.exit_code == EXIT_INTERRUPTED
        _assert_log(out, "interrupted")
