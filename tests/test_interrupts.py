"""Signals as a user sends them: real SIGINT / SIGTERM to the real command lines (subprocesses), at chosen moments.

What must hold (README exit codes): any signal at any moment gives exit 130 and one line on stderr,
never a traceback or a silent 143; a second Ctrl-C 1 ms after the first still lets the controlled stop finish:
``servo_stop`` reaches the simulator (its own count, ``ground_truth_end.servo_stops``) and the sidecar records
why the recording ended.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from control.logs import meta_path

ENTRY = {prog: f"import sys; from {prog}.cli import main; sys.exit(main())" for prog in ("ident", "control")}
"""What the console scripts ``ident`` and ``control`` run."""


def _start(prog: str, *args: str, cwd: Path) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-c", ENTRY[prog], *args], cwd=cwd, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _rows(path: Path) -> int:
    try:
        return max(0, path.read_text(encoding="utf-8").count("\n") - 1)
    except FileNotFoundError:
        return 0


def _wait_for_rows(proc: subprocess.Popen[str], log: Path, rows: int, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while _rows(log) < rows:
        assert proc.poll() is None, f"ended before logging {rows} rows: {proc.communicate()}"
        assert time.monotonic() < deadline, "the sweep never started moving"
        time.sleep(0.01)


def _finish(proc: subprocess.Popen[str]) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=60)
    return proc.returncode, out, err


@pytest.mark.parametrize("gap_s", [0.001, 0.001, 0.001, 0.0, 0.005])
def test_two_quick_ctrl_c_during_a_realtime_sweep_still_stop_the_servo_and_close_the_log(tmp_path, gap_s):
    log = tmp_path / "x.csv"
    proc = _start("ident", "sweep", "--axis", "x", "--realtime", "--quiet", "--out", str(log), cwd=tmp_path)
    _wait_for_rows(proc, log, 50)  # 0.1 s into the servoL stream at 500 Hz: the arm is moving
    os.kill(proc.pid, signal.SIGINT)
    time.sleep(gap_s)
    os.kill(proc.pid, signal.SIGINT)
    code, _, err = _finish(proc)
    assert code == 130, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    meta = yaml.safe_load(meta_path(log).read_text(encoding="utf-8"))
    assert meta["status"] != "recording" and meta["outcome"] == "interrupted"
    assert "Ctrl-C" in meta["stop_reason"]
    assert meta["ground_truth_end"]["servo_stops"] >= 1  # the simulator received the stop
    assert meta["servo_stop_ok"] is True
    assert meta["samples"] == _rows(log) >= 50  # every logged row kept and counted


@pytest.mark.parametrize("gap_s", [0.001, 0.0])
def test_two_quick_ctrl_c_during_control_run_still_stop_the_servo_and_close_the_log(tmp_path, gap_s):
    log = tmp_path / "run.csv"
    proc = _start("control", "run", "--quiet", "--duration", "300", "--log", str(log), cwd=tmp_path)
    _wait_for_rows(proc, log, 20, timeout=90.0)  # written after the 4 s bias calibration: the loop is running
    os.kill(proc.pid, signal.SIGINT)
    time.sleep(gap_s)
    os.kill(proc.pid, signal.SIGINT)
    code, _, err = _finish(proc)
    assert code == 130, err
    assert "Traceback" not in err, err
    meta = yaml.safe_load(meta_path(log).read_text(encoding="utf-8"))
    assert meta["status"] != "recording" and meta["exit_code"] == 130 and meta["stop_code"] == "interrupted"
    assert meta["ground_truth_end"]["servo_stops"] >= 1
    assert meta["summary"]["servo_stop_acknowledged"] is True
    assert meta["samples"] == _rows(log)


EARLY_COMMANDS = [  # (program, arguments, delay after the handlers are in place, s)
    ("control", ("run", "--quiet", "--duration", "5"), 0.0),  # imports, parser building
    ("control", ("run", "--quiet", "--duration", "5"), 0.5),  # config and limit checks, connecting
    ("ident", ("sweep", "--protocol", "paper", "--quiet"), 0.0),
    ("ident", ("excite", "--dry-run", "--quiet"), 0.0),
    ("ident", ("excite", "--dry-run", "--quiet"), 8.0),  # inside the design's IPOPT solve (about 40 s)
]


def _catches_sigterm(pid: int) -> bool:
    """Whether the process has a SIGTERM handler (``SigCgt`` in /proc): the command's own code has started.
    Before that the interpreter itself is starting (site imports), a moment no Python program can guard."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    caught = next(int(line.split()[1], 16) for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(caught & (1 << (signal.SIGTERM - 1)))


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("prog,args,delay", EARLY_COMMANDS)
def test_a_signal_while_a_command_starts_is_one_line_and_exit_130(tmp_path, prog, args, delay, sig):
    proc = _start(prog, *args, cwd=tmp_path)
    deadline = time.monotonic() + 10.0
    while not _catches_sigterm(proc.pid) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.002)
    time.sleep(delay)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(sig)
    code, out, err = _finish(proc)
    assert code == 130, (code, err)
    assert "Traceback" not in err and ("Ctrl-C" if sig == signal.SIGINT else "SIGTERM") in err, err
    sidecars = list(tmp_path.rglob("*.meta.yaml"))
    if not sidecars:  # stopped before any recording: the stop in one line, after at most the command's banner
        lines = err.strip().splitlines()
        assert len(lines) == 1 or (len(lines) == 2 and lines[0].startswith(f"{prog} ")), err
    for sidecar in tmp_path.rglob("*.meta.yaml"):  # a recording the signal cut short still says why it ended
        assert yaml.safe_load(sidecar.read_text(encoding="utf-8"))["status"] != "recording"


def test_a_finished_command_ignores_late_signals_through_interpreter_shutdown():
    # The interpreter's shutdown puts the default handlers back before it exits, so a second Ctrl-C landing then
    # killed the process (exit -2 instead of 130). After hold() the OS itself ignores both signals; the child
    # sends itself SIGINT from an atexit hook and again from a thread while the interpreter finalises.
    code = (
        "import atexit, os, signal, sys, threading, time\n"
        "from control import interrupts\n"
        "interrupts.install()\n"
        "interrupts.hold()\n"
        "assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN\n"
        "assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN\n"
        "def late():\n"
        "    for _ in range(50):\n"
        "        os.kill(os.getpid(), signal.SIGINT); time.sleep(0.001)\n"
        "threading.Thread(target=late, daemon=True).start()\n"
        "atexit.register(lambda: os.kill(os.getpid(), signal.SIGINT))\n"
        "sys.exit(130)\n"
    )
    for _ in range(5):
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 130, proc.stderr


def _slow_nlp():  # IPOPT on 2000 variables, 1000 iterations: about 7 s on a quiet machine (CasADi 3.8)
    import casadi as ca

    x = ca.SX.sym("x", 2000)
    cost = ca.sumsqr(ca.sin(x) * x - 1) + ca.sum1(ca.exp(0.01 * x))
    # No "acceptable" exit either: CasADi 3.8's IPOPT stops there after 17 iterations (0.2 s), before the signal;
    # and 1000 iterations, as 200 take 1.5 s there, too close to the 2 s the test allows after the signal.
    return ca.nlpsol("slow", "ipopt", {"x": x, "f": cost}, {"ipopt.print_level": 0, "print_time": False,
                                                           "ipopt.max_iter": 1000, "ipopt.tol": 1e-30,
                                                           "ipopt.acceptable_iter": 0})


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_a_casadi_solve_is_not_swallowed(sig):
    # CasADi runs the Python handler, catches its exception and returns "NonIpopt_Exception_Thrown": the CI run
    # of `ident excite --dry-run` that got SIGTERM during its 40 s design finished with exit 0.
    import threading

    from control import interrupts

    solver = _slow_nlp()
    with interrupts.handlers():
        interrupts.reset()
        threading.Timer(0.2, os.kill, (os.getpid(), sig)).start()
        started = time.monotonic()
        with pytest.raises(interrupts.Interrupted) as caught:
            interrupts.resurface(solver, x0=1.0)
        assert time.monotonic() - started < 2.0  # the solve ended at the signal, not after its 1000 iterations
        assert solver.stats()["return_status"] == "NonIpopt_Exception_Thrown"  # what CasADi made of it
        assert caught.value.code == interrupts.SIGNAL_REASONS[sig][0]
    assert not interrupts.shielded()  # the handlers are restored and the shield is down for the next command


def _swallowing_signal() -> None:
    """A library call that catches what a signal handler raises (as CasADi's SWIG layer or a ``__del__`` can)."""
    try:
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(1000):  # the handler runs at the next bytecode boundaries
            time.sleep(0.001)
    except KeyboardInterrupt:
        pass


def test_an_interrupt_swallowed_before_a_long_call_is_raised_again_at_its_start() -> None:
    """The CI run that lost a SIGTERM at the start of `ident excite`: the interrupt was caught somewhere before the
    40 s design, which then ran to the end. resurface() now refuses to start another call with one pending."""
    from control import interrupts

    started = []
    with interrupts.handlers():
        _swallowing_signal()
        assert interrupts.pending() is not None
        with pytest.raises(interrupts.Interrupted, match="SIGTERM"):
            interrupts.resurface(lambda: started.append(1))
    assert started == []


def test_a_command_that_swallowed_the_signal_still_exits_130(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Even if nothing long follows: run_cli ends a command that returned 0 with an interrupt pending as interrupted."""
    from control.cli.common import run_cli

    module = tmp_path / "swallow_cmd.py"
    module.write_text("import os, signal, time\n"
                      "def add_parser(sub):\n"
                      "    p = sub.add_parser('swallow')\n"
                      "    def run(args):\n"
                      "        try:\n"
                      "            os.kill(os.getpid(), signal.SIGTERM)\n"
                      "            for _ in range(1000):\n"
                      "                time.sleep(0.001)\n"
                      "        except KeyboardInterrupt:\n"
                      "            pass\n"
                      "        return 0\n"
                      "    p.set_defaults(func=run)\n", encoding="utf-8")
    sys.path.insert(0, str(tmp_path))
    try:
        code = run_cli("demo-prog", "a test program", ["swallow_cmd"], ["swallow"])
    finally:
        sys.path.remove(str(tmp_path))
    assert code == 130
    assert "terminated by SIGTERM" in capsys.readouterr().err
