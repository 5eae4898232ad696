"""``ident sweep``: the paper's sinusoidal identification sweeps (Eqs. 1 and 4), checked, executed and logged.

Everything is checked before anything moves (:func:`trajectories.preflight.preflight`); bad input or a path that
breaks a limit is one line on stderr, exit 2, and no file is written. The run itself is :mod:`ident.sweep`.
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from configs import DEFAULT_ROBOT
from control.cli.common import (add_robot_or_scenario, check_output_path, positive_number, settle_seconds,
                                whole_number)
from control.exit_codes import EXIT_BAD_INPUT
from ident.options import SETTLE_S
from trajectories.paper_protocol import (DEFAULT_FREQUENCY_HZ, DEFAULT_ROTATION_AMPLITUDE_RAD,
                                         DEFAULT_ROTATION_DURATION_S, DEFAULT_TRANSLATION_AMPLITUDE_M,
                                         DEFAULT_TRANSLATION_CYCLES)

if TYPE_CHECKING:  # annotations only; the run functions import what they call
    from ident.sweep import SweepOutcome
    from trajectories.sweeps import SinusoidalSweep

PROG = "ident sweep"

EPILOG = """\
units: --amplitude is in millimetres for translations and in degrees with --rotation; --frequency in Hz;
--duration in s; --cycles counts every period of the sine, including the smooth ramp-up (first) and
ramp-down (last) period, so 4 cycles at 0.5 Hz last 8 s. Inside the code and in the logs everything is SI.

paper defaults (Section 2.2): translations 100 mm along X and Y, 40 mm along Z, 0.5 Hz, 4 cycles;
rotations about world axes through the TCP, 12 deg, 0.5 Hz, 12 s.

sequence: preflight of the whole path at the control rate (nothing moves if it fails) -> connect (simulator
unless --robot HOST) -> payload 0 -> moveJ to home_q (robot limits file) -> settle -> zero the F/T sensor ->
servoL at --rate (lookahead 0.05 s, gain 500) -> servoStop. One log row per control cycle, written as it goes.
Default log: logs/sweep-<translation|rotation>-<axis>-<UTC>.csv with a .meta.yaml sidecar.

exit status: 0 done; 2 bad input or refused by preflight (nothing moved, nothing written); 3 fault during the
sweep (log kept, reason in the sidecar); 130 interrupted by Ctrl-C or SIGTERM (log kept).

examples:
  ident sweep --axis x                                 # 100 mm, 0.5 Hz, 4 cycles on the simulator
  ident sweep --axis z --rotation --amplitude 8        # 8 deg about world Z for 12 s
  ident sweep --protocol paper --out-dir logs/ident1   # all six sweeps of the paper into one folder
"""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``ident sweep``."""
    p = subparsers.add_parser(
        "sweep", help="sinusoidal identification sweep (Eqs. 1 and 4), checked against limits, logged",
        description=__doc__.replace("``", "").split("\n\n")[0], epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    what = p.add_argument_group("what to sweep")
    what.add_argument("--axis", choices=("x", "y", "z", "all"),
                      help="world axis to translate along (or rotate about, with --rotation); 'all' runs x, y, z")
    what.add_argument("--rotation", action="store_true",
                      help="rotate about the world axis through the TCP (Eq. 4) instead of translating (Eq. 1)")
    what.add_argument("--protocol", choices=("paper",),
                      help="run the paper's whole protocol: translations x, y, z then rotations x, y, z")
    what.add_argument("--static", action="store_true",
                      help="the static-pose protocol instead of a sweep: --poses orientations tilted up to 60 deg "
                           "about the TCP, each reached by a checked moveJ, settled 1.5 s and averaged 2 s "
                           "(mass, CoM and sensor bias from gravity alone; ident fit takes the log)")
    what.add_argument("--poses", type=whole_number("--poses"), default=None, metavar="N",
                      help="with --static: number of poses (default 12, at least 3)")
    what.add_argument("--amplitude", type=positive_number("amplitude"), metavar="A",
                      help="amplitude: mm for translations (default 100 along x/y, 40 along z), "
                           "deg with --rotation (default 12)")
    what.add_argument("--frequency", type=positive_number("frequency"), metavar="F",
                      help=f"sine frequency in Hz (default {DEFAULT_FREQUENCY_HZ:g})")
    length = what.add_mutually_exclusive_group()
    length.add_argument("--cycles", type=positive_number("cycles"), metavar="N",
                        help="periods including the ramp-up and ramp-down ones "
                             f"(default {DEFAULT_TRANSLATION_CYCLES:g} for translations)")
    length.add_argument("--duration", type=positive_number("duration"), metavar="S",
                        help=f"length in s (default {DEFAULT_ROTATION_DURATION_S:g} for rotations)")
    how = p.add_argument_group("how to run it")
    how.add_argument("--rate", type=whole_number("--rate", unit="Hz"), choices=(125, 500), default=500,
                     help="servoL control and logging rate in Hz (default 500, the e-series' native rate; "
                          "125 is the paper's admittance-loop rate)")
    add_robot_or_scenario(how, "simulator scenario YAML (default configs/scenarios/default.yaml)")
    how.add_argument("--limits", type=Path, metavar="FILE", default=DEFAULT_ROBOT,
                     help="robot limits YAML: start joints home_q, workspace, speeds (default configs/robot.yaml)")
    how.add_argument("--settle", type=settle_seconds, default=SETTLE_S, metavar="S",
                     help=f"rest at the start pose before zeroing the sensor, s (default {SETTLE_S:g})")
    how.add_argument("--realtime", action="store_true", help="pace the simulator at wall-clock speed")
    how.add_argument("--quiet", action="store_true", help="no progress bar")
    out = p.add_argument_group("output")
    out.add_argument("--out", type=Path, metavar="FILE.csv", help="log file for a single sweep")
    out.add_argument("--out-dir", type=Path, metavar="DIR",
                     help="folder for the logs (default logs/, or logs/sweep-protocol-<UTC>/ with --protocol)")
    from control.view.cli_args import add_view_arguments

    add_view_arguments(p, "the sweeps' paths, preflight verdict and closest approach to each limit before they move")
    p.set_defaults(func=run)
    return p


class _BadInput(Exception):
    pass


MIN_SWEEP_PERIODS = 10
"""Shortest sweep, in control periods: fewer samples cannot show an acceleration the fit could use."""
MAX_STATIC_POSES = 100
"""Most poses of ``--static``: each rests (settling and averaging, 3.5 s by default) after its moveJ, so 100 poses
are already about 8 minutes on the arm; more add no orientation the fit needs (the plan tilts at most 60 deg)."""


def _check_streamable(sweep: SinusoidalSweep, rate_hz: float) -> None:
    """Refuse a sweep the control stream cannot carry: its sine above the stream's Nyquist rate (half the servoL
    rate), or shorter than :data:`MIN_SWEEP_PERIODS` control periods."""
    nyquist = 0.5 * rate_hz
    if not sweep.frequency < nyquist:
        raise _BadInput(f"--frequency {sweep.frequency:g} Hz is not below the {rate_hz:g} Hz stream's Nyquist rate "
                        f"({nyquist:g} Hz): the sine cannot be streamed; choose a frequency well below it "
                        f"(default {DEFAULT_FREQUENCY_HZ:g} Hz)")
    if sweep.duration * rate_hz < MIN_SWEEP_PERIODS:
        raise _BadInput(f"the sweep lasts {sweep.duration:.3g} s, fewer than {MIN_SWEEP_PERIODS} control periods at "
                        f"{rate_hz:g} Hz: lengthen it (--cycles, --duration) or lower --frequency")


def _plan(args: argparse.Namespace, start_pose: Any) -> list[SinusoidalSweep]:
    """The sweeps the flags ask for, in SI (amplitudes converted from mm or deg)."""
    from trajectories.sweeps import RotationSweep, SinusoidalSweep, TranslationSweep

    length = {"cycles": args.cycles, "duration": args.duration}
    freq = args.frequency or DEFAULT_FREQUENCY_HZ
    if args.protocol:
        if args.amplitude is not None:
            raise _BadInput("--amplitude cannot be combined with --protocol (its sweeps mix mm and degrees)")
        if args.axis or args.rotation:
            raise _BadInput("--protocol runs every axis of both kinds; drop --axis/--rotation")
        specs = [(False, a) for a in "xyz"] + [(True, a) for a in "xyz"]
    else:
        if not args.axis:
            raise _BadInput("choose --axis x, y, z or all (or --protocol paper)")
        axes = "xyz" if args.axis == "all" else args.axis
        specs = [(bool(args.rotation), a) for a in axes]
    sweeps: list[SinusoidalSweep] = []
    for rotation, axis in specs:
        try:
            if rotation:
                amp = math.radians(args.amplitude) if args.amplitude is not None else DEFAULT_ROTATION_AMPLITUDE_RAD
                sweeps.append(RotationSweep(start_pose, axis, amplitude=amp, frequency=freq, **length))
            else:
                amp = args.amplitude / 1e3 if args.amplitude is not None else DEFAULT_TRANSLATION_AMPLITUDE_M[axis]
                sweeps.append(TranslationSweep(start_pose, axis, amplitude=amp, frequency=freq, **length))
        except ValueError as exc:
            raise _BadInput(str(exc)) from None
        _check_streamable(sweeps[-1], float(args.rate))
    return sweeps


def _outputs(args: argparse.Namespace, sweeps: list[SinusoidalSweep]) -> list[Path]:
    from control.logs import meta_path, utc_stamp

    stamp = utc_stamp()
    if args.out is not None:
        if len(sweeps) > 1:
            raise _BadInput("--out names one log; use --out-dir for several sweeps")
        if args.out_dir is not None:
            raise _BadInput("give --out or --out-dir, not both")
        paths = [args.out]
    else:
        folder = args.out_dir or (Path("logs") / f"sweep-protocol-{stamp}" if args.protocol else Path("logs"))
        paths = [folder / f"sweep-{s.kind}-{s.axis_name}-{stamp}.csv" for s in sweeps]
    flag = "--out" if args.out is not None else "--out-dir"
    for path in paths:
        fix = "choose another --out/--out-dir or remove it"
        check_output_path(path, flag, suffixes=(".csv",), refuse_existing=fix)
        check_output_path(meta_path(path), f"{flag} (sidecar)", refuse_existing=fix)
    return paths


def _command_line(args: argparse.Namespace, sweep: SinusoidalSweep) -> str:
    """An equivalent command for this one sweep, every parameter explicit (reproducible from the sidecar)."""
    amp = math.degrees(sweep.amplitude) if sweep.kind == "rotation" else sweep.amplitude * 1e3
    parts = ["ident", "sweep", "--axis", sweep.axis_name] + (["--rotation"] if sweep.kind == "rotation" else [])
    parts += ["--amplitude", f"{amp:.10g}", "--frequency", f"{sweep.frequency:.10g}",
              "--duration", f"{sweep.duration:.10g}", "--rate", str(args.rate), "--limits", str(args.limits),
              "--settle", f"{args.settle:g}"]
    parts += ["--robot", args.robot] if args.robot else (["--scenario", str(args.scenario)] if args.scenario else [])
    return shlex.join(parts)


def _meta(args: argparse.Namespace, sweep: SinusoidalSweep) -> dict[str, Any]:
    params = sweep.describe()
    if sweep.kind == "rotation":
        params["amplitude_deg"] = math.degrees(sweep.amplitude)
    else:
        params["amplitude_mm"] = sweep.amplitude * 1e3
    return {
        "produced_by": "ident sweep",
        "command": _command_line(args, sweep),
        "argv": list(sys.argv),
        **{k: params[k] for k in ("kind", "axis", "amplitude", "frequency_hz", "cycles", "duration_s")},
        "sweep": params,
        "limits_file": str(args.limits),
        "scenario_file": str(args.scenario) if args.scenario else None,
    }


def _error(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _stopped(outcome: SweepOutcome) -> int:
    """The one line for a recording that ended on a fault or an interrupt; its exit code."""
    from control.logs import meta_path

    print(f"{PROG}: {outcome.status}: {outcome.reason}; {outcome.stop_line}; {outcome.samples} samples kept in "
          f"{outcome.log_path} (reason in {meta_path(outcome.log_path)})", file=sys.stderr)
    return outcome.exit_code


def run_static(args: argparse.Namespace) -> int:
    """``--static``: plan and check every pose and moveJ, then run them on the robot and log one file."""
    from control.config import load_robot_limits, load_scenario
    from control.logs import meta_path, utc_stamp
    from control.robot.registry import open_robot
    from ident.static_sweep import AVERAGE_S, POSE_SETTLE_S, check_moves, execute_static
    from trajectories.static_poses import DEFAULT_POSES, plan_static_poses

    clash = [flag for flag, on in (("--axis", args.axis), ("--rotation", args.rotation), ("--protocol", args.protocol),
                                   ("--amplitude", args.amplitude is not None), ("--frequency", args.frequency is not None),
                                   ("--cycles", args.cycles is not None), ("--duration", args.duration is not None),
                                   ("--view", args.view)) if on]
    if clash:
        return _error(f"--static moves through poses, not a sweep: drop {', '.join(clash)}")
    if args.robot and args.scenario:
        return _error("--scenario configures the simulator; it cannot be used with --robot")
    if not (math.isfinite(args.settle) and 0.0 <= args.settle <= 60.0):
        return _error(f"--settle must be between 0 and 60 s, got {args.settle:g}")
    if args.out is not None and args.out_dir is not None:
        return _error("give --out or --out-dir, not both")
    limits = load_robot_limits(args.limits)
    scenario = load_scenario(args.scenario) if args.scenario else None
    n = DEFAULT_POSES if args.poses is None else args.poses
    if n > MAX_STATIC_POSES:
        return _error(f"--poses {n} is more than the {MAX_STATIC_POSES} a static run holds (each pose rests "
                      f"{POSE_SETTLE_S + AVERAGE_S:g} s after its moveJ); choose at most {MAX_STATIC_POSES}")
    poses = plan_static_poses(limits, n)  # PreflightError: one line, exit 2 (ident.cli)
    path = args.out if args.out is not None else (args.out_dir or Path("logs")) / f"sweep-static-{utc_stamp()}.csv"
    flag = "--out" if args.out is not None else "--out-dir"
    fix = "choose another --out/--out-dir or remove it"
    check_output_path(path, flag, suffixes=(".csv",), refuse_existing=fix)
    check_output_path(meta_path(path), f"{flag} (sidecar)", refuse_existing=fix)
    robot = open_robot(args.robot, scenario, rate_hz=float(args.rate), realtime=args.realtime)
    try:
        check_moves(robot.state().q, poses, limits)  # before anything moves or the log exists
        command = shlex.join(["ident", "sweep", "--static", "--poses", str(n), "--rate", str(args.rate), "--limits",
                              str(args.limits), "--settle", f"{args.settle:g}"]
                             + (["--robot", args.robot] if args.robot else
                                (["--scenario", str(args.scenario)] if args.scenario else [])))
        meta = {"produced_by": "ident sweep", "command": command, "argv": list(sys.argv), "kind": "static",
                "poses": n, "limits_file": str(args.limits), "scenario_file": str(args.scenario) if args.scenario else None}
        outcome = execute_static(robot, poses, limits, path, meta, float(args.rate), settle_s=args.settle,
                                 progress=not args.quiet)
    finally:
        robot.disconnect()
    if not outcome.ok:
        return _stopped(outcome)
    print(f"{outcome.log_path}  ({outcome.samples} samples, {n} static poses at {args.rate} Hz; sidecar "
          f"{meta_path(outcome.log_path).name})")
    return 0


def run(args: argparse.Namespace) -> int:
    """Plan, preflight every sweep, then run them on one robot connection; stop at the first that fails."""
    from control.config import load_robot_limits, load_scenario
    from control.logs import meta_path
    from control.robot.registry import open_robot
    from ident.sweep import SweepOutcome, execute_sweep
    from trajectories.limits import PreflightError
    from trajectories.preflight import PreflightReport, preflight
    from trajectories.ur10e import UR10eModel

    if args.static:
        return run_static(args)
    if args.poses is not None:
        return _error("--poses goes with --static")
    if args.view:
        from control.view.cli_args import check_view_arguments

        check_view_arguments(args)
    limits = load_robot_limits(args.limits)
    scenario = load_scenario(args.scenario) if args.scenario else None
    model = UR10eModel()
    start_pose = model.fk_pose(limits.home_q)
    try:
        sweeps = _plan(args, start_pose)
        paths = _outputs(args, sweeps)
    except _BadInput as exc:
        return _error(str(exc))
    reports: list[PreflightReport] = []
    for sweep in sweeps:
        try:
            reports.append(preflight(sweep, limits, float(args.rate), model=model))
        except PreflightError as exc:
            where = "along" if sweep.kind == "translation" else "about"
            raise PreflightError(f"{sweep.kind} sweep {where} {sweep.axis_name}: {exc}") from None
    if args.view:
        from control.view.preflight_view import confirm_start, show_preflight

        view, player = show_preflight([(f"{s.kind} {s.axis_name}", r) for s, r in zip(sweeps, reports)], limits,
                                      args.view_host, args.view_port, args.view_allow_remote)
        try:
            confirm_start(view.url, args.view_linger, "start the sweep" + ("s" if len(sweeps) > 1 else ""))
        finally:
            player.close()
            view.stop()

    outcomes: list[SweepOutcome] = []
    robot = open_robot(args.robot, scenario, rate_hz=float(args.rate), realtime=args.realtime)
    try:
        for i, (sweep, report, path) in enumerate(zip(sweeps, reports, paths)):
            label = f"{sweep.kind} {sweep.axis_name} ({i + 1}/{len(sweeps)})" if len(sweeps) > 1 else \
                f"{sweep.kind} {sweep.axis_name}"
            outcome = execute_sweep(robot, sweep, report, limits, path, _meta(args, sweep), settle_s=args.settle,
                                    progress=not args.quiet, label=label)
            outcomes.append(outcome)
            if not outcome.ok:
                return _stopped(outcome)
            print(f"{outcome.log_path}  ({outcome.samples} samples, {sweep.kind} {sweep.axis_name}, "
                  f"{sweep.duration:g} s at {args.rate} Hz; sidecar {meta_path(outcome.log_path).name})")
    finally:
        robot.disconnect()
    return 0
