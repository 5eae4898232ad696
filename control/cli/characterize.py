"""``control characterize``: measure the servo's command-to-actual response and the wrench–motion skew.

Thin: the sweeps are :mod:`trajectories.multisine`, checked by :func:`trajectories.preflight.preflight` and run by
:func:`ident.sweep.execute_sweep`; the fits are :mod:`control.analysis.characterization`; the section is written with
:func:`control.config.with_servo_response` (every other line of the robot config kept) and
:func:`control.config.write_text_atomic` (a ``.bak`` of the previous file).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

from configs import DEFAULT_MOCKUP, DEFAULT_ROBOT, SERVO_AXES
from control.cli.common import add_robot_or_scenario, check_output_path, whole_number
from control.exit_codes import EXIT_BAD_INPUT

PROG = "control characterize"
RATES = (125.0, 500.0)

HELP = """\
Measure how the robot answers servoL: at the start pose (robot limits home_q), per axis a small multisine through
servoL — 13 lines log-spaced over 0.2–15 Hz, ≈ ±3 mm along x/y/z and ≈ ±0.3° about x/y/z, 13 s with 2 periods —
checked by preflight before anything moves. From each log it fits the command-to-actual response as the
controller's servo model (lookahead 0.05 s, gain 500) times an extra delay d and a first-order lag τ, with 1σ; and
from all of them the time skew s between the wrench and the motion samples, from the wrench the configured payload
(--config) must produce under the measured motion, with 1σ. Writes `servo_response:` (with provenance) into the
robot config --out; a Bode figure and a JSON into --report DIR. The simulator by default; a real UR10e only with
--robot HOST.

units: delays, lags and skews in the output are seconds (the summary line in ms); bandwidths Hz.
exit status: 0 done; 2 bad input or refused by preflight (nothing moved, nothing written); 3 a fault during a sweep
(servo stopped, logs kept, no config written); 130 interrupted (the same).
"""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser("characterize", help="measure the servo's response and the wrench–motion skew",
                              description=HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_robot_or_scenario(p, "simulator scenario (true mock-up, sensor, servo truth) [configs/scenarios/default.yaml]")
    p.add_argument("--axes", default=",".join(SERVO_AXES), metavar="LIST",
                   help="comma-separated axes: x, y, z (translation, m) and rx, ry, rz (rotation about world axes "
                        f"through the TCP) [{','.join(SERVO_AXES)}]")
    p.add_argument("--config", type=Path, default=DEFAULT_MOCKUP, metavar="FILE",
                   help=f"mock-up config whose payload (kg, m, kg·m²) makes the expected wrench [{DEFAULT_MOCKUP}]")
    p.add_argument("--limits", type=Path, default=DEFAULT_ROBOT, metavar="FILE",
                   help=f"robot limits: home_q (rad), workspace box (m) [{DEFAULT_ROBOT}]")
    p.add_argument("--out", type=Path, default=None, metavar="FILE.yaml",
                   help="robot config to write servo_response: into (its other lines kept, previous file as "
                        "FILE.yaml.bak) [the --limits file]")
    p.add_argument("--report", type=Path, default=None, metavar="DIR",
                   help="folder for servo_response.png (Bode) and characterize.json")
    p.add_argument("--log-dir", type=Path, default=None, metavar="DIR",
                   help="folder for the sweep logs (one per axis) [logs/characterize-UTCSTAMP]")
    p.add_argument("--rate", type=float, default=500.0, metavar="HZ",
                   help="servoL stream rate, Hz: 500 (RTDE native) or 125 [500]")
    p.add_argument("--periods", type=whole_number("--periods", lo=1), default=2, metavar="N",
                   help="multisine periods (5 s each) analysed per axis [2]")
    p.add_argument("--realtime", action="store_true", help="pace the simulator at wall-clock speed")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=run)
    return p


def _error(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def run(args: argparse.Namespace) -> int:
    """Check every input and output, sweep each axis (:func:`_record`), analyse, write the section
    (:func:`_write_response`)."""
    from control.config import load_mockup, load_robot_limits, load_scenario

    if args.rate not in RATES:
        return _error(f"--rate must be 125 or 500 Hz, got {args.rate:g}")
    axes = [a.strip().lower() for a in args.axes.split(",") if a.strip()]
    bad = [a for a in axes if a not in SERVO_AXES]
    if not axes or bad or len(set(axes)) != len(axes):
        return _error(f"--axes {args.axes!r}: give distinct axes from {', '.join(SERVO_AXES)}, comma-separated")
    payload = load_mockup(args.config).payload
    limits = load_robot_limits(args.limits)
    out, log_dir, logs = _check_outputs(args, axes)
    scenario = None
    if args.robot is None:
        scenario = load_scenario(args.scenario) if args.scenario else load_scenario()
    sweeps, reports = _checked_sweeps(args, axes, limits)
    target = f"robot {args.robot}" if args.robot else f"simulator ({scenario.name if scenario else ''})"
    print(f"{PROG}: {target} at {args.rate:g} Hz, axes {', '.join(axes)}, logs in {log_dir}", file=sys.stderr)
    command = shlex.join(["control"] + sys.argv[1:]) if sys.argv and sys.argv[0].endswith("control") else \
        shlex.join(sys.argv)
    code = _record(args, scenario, limits, list(zip(axes, sweeps, reports, logs)), command)
    if code is not None:
        return code
    return _write_response(args, payload, sweeps, logs, out, command)


def _check_outputs(args: argparse.Namespace, axes: list[str]) -> tuple[Path, Path, list[Path]]:
    """The robot config written, the log folder and each axis's log: checked before anything moves."""
    from control.config import load_robot_limits
    from control.logs import meta_path, utc_stamp

    out = args.out if args.out is not None else args.limits
    check_output_path(out, "--out", suffixes=(".yaml", ".yml"))
    if Path(out).exists():
        load_robot_limits(out)  # the section goes into a valid robot config, or nothing is written
    if args.report is not None:
        check_output_path(args.report, "--report", folder=True)
    log_dir = args.log_dir if args.log_dir is not None else Path("logs") / f"characterize-{utc_stamp()}"
    check_output_path(log_dir, "--log-dir", folder=True)
    logs = [log_dir / f"characterize-{a}.csv" for a in axes]
    for path in logs:
        fix = "choose another --log-dir"
        check_output_path(path, "--log-dir", suffixes=(".csv",), refuse_existing=fix)
        check_output_path(meta_path(path), "--log-dir (sidecar)", refuse_existing=fix)
    return Path(out), Path(log_dir), logs


def _checked_sweeps(args: argparse.Namespace, axes: list[str], limits: Any) -> tuple[list[Any], list[Any]]:
    """One multisine per axis from the start pose, each with its passed preflight at the control rate."""
    from trajectories.limits import PreflightError
    from trajectories.multisine import characterization_sweep
    from trajectories.preflight import preflight
    from trajectories.ur10e import UR10eModel

    model = UR10eModel()
    start = model.fk_pose(limits.home_q)
    sweeps = [characterization_sweep(start, a, args.periods) for a in axes]
    reports = []
    for a, sweep in zip(axes, sweeps):
        try:
            reports.append(preflight(sweep, limits, float(args.rate), model=model))
        except PreflightError as exc:
            raise PreflightError(f"characterization sweep {a}: {exc}") from None
    return sweeps, reports


def _record(args: argparse.Namespace, scenario: Any, limits: Any, plan: list[tuple[str, Any, Any, Path]],
            command: str) -> int | None:
    """Run and log every axis's sweep; the exit code of the first that did not complete (after its line), else
    None."""
    from control.robot.registry import open_robot
    from ident.sweep import execute_sweep

    robot = open_robot(args.robot, scenario, rate_hz=float(args.rate), realtime=args.realtime)
    try:
        for i, (a, sweep, report, path) in enumerate(plan):
            meta = {"produced_by": PROG, "command": command, "axis": a, "sweep": sweep.describe(),
                    "limits_file": str(args.limits), "scenario_file": str(args.scenario) if args.scenario else None}
            outcome = execute_sweep(robot, sweep, report, limits, path, meta, progress=not args.quiet,
                                    label=f"characterize {a} ({i + 1}/{len(plan)})")
            if not outcome.ok:
                print(f"{PROG}: {outcome.status}: {outcome.reason}; {outcome.stop_line}; {outcome.samples} samples kept in "
                      f"{outcome.log_path}; no servo_response written", file=sys.stderr)
                return outcome.exit_code
    finally:
        robot.disconnect()
    return None


def _write_response(args: argparse.Namespace, payload: Any, sweeps: list[Any], logs: list[Path], out: Path,
                    command: str) -> int:
    """Analyse the logs and write ``servo_response:`` into the robot config (and the report, when asked for)."""
    import json

    from control.analysis.characterization import (analyse_axis, analyse_skew, bode_figure, format_results,
                                                   servo_response_section)
    from control.config import servo_response_of_text, with_servo_response, write_text_atomic
    from control.logs import read_log, utc_now
    from ident.sweep import SERVO_GAIN, SERVO_LOOKAHEAD_S

    data = [read_log(p) for p in logs]
    rate = float(args.rate)
    results = [analyse_axis(s, d, SERVO_LOOKAHEAD_S, SERVO_GAIN, rate) for s, d in zip(sweeps, data)]
    skew = analyse_skew(data, payload)
    provenance = {
        "date": utc_now(),
        "produced_by": PROG,
        "robot": args.robot,
        "scenario": None if args.robot else (str(args.scenario) if args.scenario else "default"),
        "payload_config": str(args.config),
        "logs": [str(p) for p in logs],
        "command": command,
    }
    section = servo_response_section(results, skew, SERVO_LOOKAHEAD_S, SERVO_GAIN, rate, provenance)
    base = Path(out).read_text(encoding="utf-8") if Path(out).exists() else Path(args.limits).read_text(encoding="utf-8")
    text = with_servo_response(base, section)
    servo_response_of_text(text, out)  # what is written reads back as a valid section, or nothing is written
    backup = write_text_atomic(out, text)
    for line in format_results(results, skew):
        print(line)
    print(f"{out}: servo_response written" + (f" (previous file kept as {backup})" if backup else ""))
    if args.report is not None:
        figure = bode_figure(results, SERVO_LOOKAHEAD_S, SERVO_GAIN, rate, Path(args.report) / "servo_response.png")
        (Path(args.report) / "characterize.json").write_text(json.dumps(section, indent=2, default=str),
                                                            encoding="utf-8")
        print(f"{figure}  (Bode: measured lines, the controller's model, the fit)")
    return 0
