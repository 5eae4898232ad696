"""``control run``: the free-floating emulator (the paper's Section 2.3 admittance controller) as a real-time loop."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

from configs import DEFAULT_MOCKUP, DEFAULT_ROBOT, SCENARIO_DIR
from control.cli.common import check_output_path, positive_number, robot_host, whole_number

DEFAULT_RUN_SCENARIO = SCENARIO_DIR / "push_x.yaml"
"""The simulator scenario of a plain ``control run``: one impulsive push along world X, then a coast."""
DEFAULT_SIM_DURATION_S = 20.0
RATES = (125.0, 500.0)

HELP = """\
Run the admittance controller: the arm moves the mock-up as if it floated free, driven by the wrench a person
applies (paper Section 2.3). On the simulator by default (scenario push_x: one push along world X after the 4 s
bias calibration); a real UR10e only with --robot HOST.

Sequence: set the payload (config mass and CoM), moveJ to robot.yaml home_q, calibrate the static bias at rest
(refused if someone touches the mock-up), then per period: read, controller step, workspace check, servoL
(lookahead 0.05 s, gain 500), log. Stops (always servoStop, log closed, reason in NAME.meta.yaml): duration reached
(exit 0); Ctrl-C or SIGTERM (exit 130); connection lost, protective/emergency stop, NaN or missing wrench, servoL
refused, workspace box, loop overruns (exit 3).
"""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser("run", help="the admittance controller as a real-time loop (simulator by default)",
                              description=HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", type=Path, default=DEFAULT_MOCKUP, metavar="FILE",
                   help=f"mock-up and controller config (payload kg, m, kg·m²; Table 1 parameters) [{DEFAULT_MOCKUP}]")
    p.add_argument("--scenario", type=Path, default=None, metavar="FILE",
                   help=f"simulator scenario (true mock-up, sensor, pushes, faults) [{DEFAULT_RUN_SCENARIO}]")
    p.add_argument("--robot", type=robot_host, default=None, metavar="HOST",
                   help="IP address of a real UR10e (or `control fake-ur`); without it, the simulator")
    p.add_argument("--duration", type=positive_number("--duration", "s"), default=None, metavar="S",
                   help=f"run time after the bias calibration, s [{DEFAULT_SIM_DURATION_S:g} on the simulator, "
                        "until Ctrl-C on a robot]")
    p.add_argument("--rate", type=positive_number("--rate", "Hz"), default=125.0, metavar="HZ",
                   help="control rate, Hz: 125 (the paper's) or 500 (RTDE native); per-step parameters are "
                        "rescaled to keep the physical behaviour [125]")
    p.add_argument("--realtime", action="store_true",
                   help="pace the simulator at wall-clock speed (implied by --view: a person watches it)")
    p.add_argument("--log", type=Path, default=None, metavar="FILE.csv",
                   help="log file (ur_rtde column names + NAME.meta.yaml) [logs/run-UTCSTAMP.csv]; an existing "
                        "one is refused unless --overwrite")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing --log and its sidecar (default: refuse, a recording is never lost)")
    p.add_argument("--limits", type=Path, default=None, metavar="FILE",
                   help="robot limits: home_q, workspace box (m) [the scenario's robot_limits on the simulator, "
                        f"else {DEFAULT_ROBOT}]")
    p.add_argument("--max-overruns", type=whole_number("--max-overruns", lo=0), default=None, metavar="N",
                   help="late periods of the loop tolerated within 1 s before a fault stop (a late period is "
                        "caught up on the robot's clock; this stops a loop that cannot keep its rate) "
                        "[a quarter of the periods: 31 at 125 Hz, 125 at 500 Hz]")
    p.add_argument("--assume-servo-model", action="store_true",
                   help="with --robot and inertial_compensation: accept the controller's servo model (lookahead, "
                        "gain; no extra delay or lag, no wrench–motion skew) when the robot config has no measured "
                        "servo_response (control characterize); without it the improved mode is refused there")
    p.add_argument("--quiet", action="store_true", help="no live status line")
    from control.view.cli_args import add_view_arguments

    add_view_arguments(p, "the arm, the mock-up, the workspace box, the body's path and live panels")
    p.set_defaults(func=run)
    return p


def _check_improved_mode(args: argparse.Namespace, config: Any) -> tuple[Any, dict[str, Any]]:
    """The improved push phase's gate, before anything connects or moves: its stability region under the measured
    servo response when the robot config has one (else the controller's servo model), refused on a real robot
    without a measured response unless --assume-servo-model; the measured skew goes to the pipeline unless the
    config sets ``push_phase.wrench_skew_s``. The contact mode's gate likewise: its margin (the range of true over
    configured contact stiffness it stays stable over) at the same servo. Returns the config to run with and what
    the sidecar records of the gates (``stability``)."""
    from dataclasses import replace

    from control.config import ConfigError, load_servo_response
    from control.law.push_phase.stability import ServoModel, check_compensation_settings, check_contact_margin

    response = load_servo_response(args.limits)
    if response is None and args.robot is not None and not args.assume_servo_model:
        raise ConfigError(args.limits, "servo_response", "is missing: the improved push phase (inertial_compensation: "
                          "true) on a real robot needs the measured servo response and wrench–motion skew",
                          f"run control characterize --robot {args.robot} first, or pass --assume-servo-model to "
                          "accept the controller's servo model (lookahead, gain, no extra delay or lag, no skew)")
    params = config.controller.for_rate(float(args.rate))
    servo = ServoModel.from_params(params, measured=response)
    check_compensation_settings(params, config.payload, servo=servo,
                                where=f"{args.config}: controller (checked with the {servo.describe()})")
    print(f"control run: improved push phase inside its stability region with the {servo.describe()}"
          + (f", from {args.limits}" if response is not None else ""), file=sys.stderr)
    gates: dict[str, Any] = {"servo": servo.source, "servo_model": servo.describe()}
    if params.contact_emulation:
        lo, hi = check_contact_margin(params, float(config.payload.mass), servo,
                                      where=f"{args.config}: controller (checked with the {servo.describe()})")
        gates["contact_margin"] = [lo, hi]
        print(f"control run: contact mode stable for a true contact stiffness of {lo:.2f}–{hi:.2f}× "
              f"contact_stiffness (damping in proportion) with the {servo.describe()}", file=sys.stderr)
    opts = config.controller.push_phase
    if opts.wrench_skew_s is None and response is not None and response.wrench_skew_s is not None:
        skew = max(0.0, float(response.wrench_skew_s))
        print(f"control run: wrench–motion skew {skew * 1e3:.2f} ms (measured) aligned", file=sys.stderr)
        config = replace(config, controller=replace(config.controller, push_phase=replace(opts, wrench_skew_s=skew)))
    return config, gates


def run(args: argparse.Namespace) -> int:
    from control.config import load_mockup, load_robot_limits, load_scenario
    from control.logs import meta_path, utc_stamp
    from control.runner import RunOptions, check_start_pose, format_summary
    from control.runner import run as run_loop

    if args.rate not in RATES:
        print(f"control run: error: --rate must be 125 or 500 Hz, got {args.rate:g}", file=sys.stderr)
        return 2
    if args.duration is not None and not args.duration > 0.0:
        print(f"control run: error: --duration must be > 0 s, got {args.duration:g}", file=sys.stderr)
        return 2
    if args.max_overruns is not None and args.max_overruns < 0:
        print("control run: error: --max-overruns must be ≥ 0", file=sys.stderr)
        return 2
    if args.view:
        from control.view.cli_args import check_view_arguments

        check_view_arguments(args)
    config = load_mockup(args.config)
    scenario_path = (args.scenario or DEFAULT_RUN_SCENARIO) if args.robot is None else None
    scenario = load_scenario(scenario_path) if scenario_path is not None else None
    if args.limits is None:  # on the simulator, the robot config the scenario names (its start pose and box)
        args.limits = (scenario.robot_limits if scenario is not None else None) or DEFAULT_ROBOT
    limits = load_robot_limits(args.limits)
    gates: dict[str, Any] = {}
    if config.controller.inertial_compensation:
        config, gates = _check_improved_mode(args, config)
    check_start_pose(limits, where=str(args.limits))  # before connecting, let alone moving home
    log_path = args.log if args.log is not None else Path("logs") / f"run-{utc_stamp()}.csv"
    keep = None if args.overwrite else "choose another --log, or pass --overwrite to replace it"
    check_output_path(log_path, "--log", suffixes=(".csv",), refuse_existing=keep)
    check_output_path(meta_path(log_path), "--log (sidecar)", refuse_existing=keep)
    if args.view and args.robot is None:
        args.realtime = True  # unpaced, a simulated run is over before the page has drawn its first frame
    if args.robot is not None and args.scenario is not None:
        print("control run: note: --scenario is for the simulator; ignored with --robot", file=sys.stderr)
    duration = args.duration if args.duration is not None else (DEFAULT_SIM_DURATION_S if args.robot is None else None)
    opts = RunOptions(
        config=config, limits=limits, rate_hz=float(args.rate), duration_s=duration, log_path=log_path,
        command=" ".join(shlex.quote(a) for a in sys.argv),
        status=not args.quiet, overrun_budget=args.max_overruns, limits_path=str(args.limits),
        scenario_path=str(scenario_path) if scenario_path is not None else None,
        extra_meta={"realtime": bool(args.realtime), **({"stability": gates} if gates else {}),
                    "arguments": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()
                                  if k != "func"}},
    )
    target = f"robot {args.robot}" if args.robot else f"simulator ({scenario.name if scenario else ''})"
    live = None
    if args.view:
        from control.view.live_process import open_live_view

        live = open_live_view(config.payload, limits.workspace_min, limits.workspace_max, args.view_host,
                              args.view_port, args.view_allow_remote)
        opts.monitor = live.feed.put
        print(f"control run: view on {live.url}", file=sys.stderr, flush=True)
        if args.view_wait > 0.0:
            if not live.wait_for_browser(args.view_wait):
                print(f"control run: no browser after {args.view_wait:g} s; starting anyway", file=sys.stderr)
    print(f"control run: {target} at {args.rate:g} Hz, config {args.config}, log {log_path}", file=sys.stderr)
    try:
        result = run_loop(opts, host=args.robot, scenario=scenario, realtime=bool(args.realtime))
        print(format_summary(result), file=sys.stderr)
        if live is not None:
            live.feed.finish(f"{result.reason} [{result.code}, exit {result.exit_code}]")
            live.close()
            from control.view.cli_args import hold_page

            hold_page(args.view_linger, live.url)
    finally:
        if live is not None:
            live.stop()
    return result.exit_code
