"""``ident excite``: an optimised multi-axis excitation (all ten inertial parameters at once), checked, executed, logged.

The trajectory is a Fourier series per TCP axis whose coefficients maximise the log-determinant of the
noise-weighted information matrix of the 10 inertial + 6 bias parameters, under the robot's limits
(:mod:`ident.design`, on the Fourier basis of :mod:`trajectories.fourier`). It is preflighted exactly like a sweep
and executed by the same function as ``ident sweep`` (:func:`ident.sweep.execute_sweep`); its log is an identification log for ``ident fit``.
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
from ident.options import DEFAULT_MAX_ROTATION, SETTLE_S

if TYPE_CHECKING:  # annotations only; the run functions import what they call
    import numpy as np

    from trajectories.fourier import ExcitationTrajectory

PROG = "ident excite"
DEFAULT_DURATION_S = 20.0

EPILOG = """\
units: --duration in s, --rate in Hz, --max-rotation in degrees. Inside the code, the trajectory files and the
logs everything is SI (m, rad, s).

design: per TCP axis (x, y, z translations, world rotation vector about the TCP) a Fourier series of --harmonics
harmonics with a period of about 10 s (the duration is a whole number of periods), at rest at both ends; the
coefficients maximise log det of the information matrix of the 10 inertial + 6 sensor-bias parameters weighted by
the sensor noise (the scenario's, or the paper's 0.3 N / 0.02 N·m with --robot), under the workspace box, TCP
speed/acceleration, angular speed/acceleration, joint limits and speeds and the elbow/wrist singularity margins of
the robot limits file. The predicted 1σ of every parameter is printed before anything moves.

sequence: design (or --trajectory FILE) -> preflight at --rate (nothing moves if it fails) -> [--save-trajectory]
-> connect (simulator unless --robot HOST) -> payload 0 -> moveJ home_q -> settle -> zero the F/T sensor ->
servoL at --rate -> servoStop. Default log: logs/excite-<UTC>.csv with a .meta.yaml sidecar (the trajectory's
coefficients and predicted σ included). Then: ident fit --method wls LOG.

exit status: 0 done; 2 bad input, design infeasible or refused by preflight (nothing moved); 3 fault during the
run (log kept); 130 interrupted (log kept).

examples:
  ident excite                                         # 20 s optimised excitation on the simulator
  ident excite --save-trajectory exc.yaml --dry-run    # design and check only
  ident excite --trajectory exc.yaml --robot 192.168.1.10
"""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``ident excite``."""
    p = subparsers.add_parser(
        "excite", help="optimised multi-axis excitation for all ten inertial parameters, checked, logged",
        description=__doc__.replace("``", "").split("\n\n")[0], epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    d = p.add_argument_group("design")
    d.add_argument("--duration", type=positive_number("duration"), metavar="S",
                   help="length of the excitation in s (default 20; with --trajectory, the file's)")
    d.add_argument("--harmonics", type=whole_number("--harmonics", lo=1), default=10, metavar="H",
                   help="harmonics per axis (default 10: up to 1 Hz with a 10 s period)")
    d.add_argument("--max-rotation", type=positive_number("max-rotation"), default=math.degrees(DEFAULT_MAX_ROTATION),
                   metavar="DEG", help="largest rotation away from the start orientation, degrees (default 34)")
    d.add_argument("--seed", type=whole_number("--seed", lo=0), default=0, metavar="N",
                   help="seed of the optimiser's random initial guess (default 0); same seed, same design")
    d.add_argument("--trajectory", type=Path, metavar="FILE",
                   help="run a saved trajectory (YAML/JSON from --save-trajectory) instead of optimising")
    d.add_argument("--save-trajectory", type=Path, metavar="FILE",
                   help="write the trajectory (coefficients, duration, start pose, predicted σ) as YAML or JSON")
    how = p.add_argument_group("how to run it")
    how.add_argument("--rate", type=whole_number("--rate", unit="Hz"), choices=(125, 500), default=500,
                     help="servoL control and logging rate in Hz (default 500)")
    add_robot_or_scenario(how, "simulator scenario YAML (default configs/scenarios/default.yaml); its sensor "
                               "noise weights the design")
    how.add_argument("--limits", type=Path, metavar="FILE", default=DEFAULT_ROBOT,
                     help="robot limits YAML (default configs/robot.yaml)")
    how.add_argument("--settle", type=settle_seconds, default=SETTLE_S, metavar="S",
                     help=f"rest at the start pose before zeroing the sensor, s (default {SETTLE_S:g})")
    how.add_argument("--realtime", action="store_true", help="pace the simulator at wall-clock speed")
    how.add_argument("--quiet", action="store_true", help="no progress bar or optimiser progress")
    how.add_argument("--dry-run", action="store_true", help="design, check and print; do not move")
    from control.view.cli_args import add_view_arguments

    add_view_arguments(p, "the excitation's path, preflight verdict and closest approach to each limit before it "
                          "moves (with --dry-run: instead of moving)")
    out = p.add_argument_group("output")
    out.add_argument("--out", type=Path, metavar="FILE.csv", help="log file (default logs/excite-<UTC>.csv)")
    p.set_defaults(func=run)
    return p


def _error(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def format_design(traj: ExcitationTrajectory, information: np.ndarray, params: Any | None,
                  rate_hz: float) -> str:
    """The trajectory and its predicted 1σ per parameter, as printed before moving."""
    import numpy as np

    from ident.design import log_det, predicted_std, user_std
    from ident.regressor import PARAMETER_NAMES, PARAMETER_UNITS

    samples = traj.sample_at_rate(rate_hz)
    pos = samples.pose[:, :3] - traj.start_pose[:3]
    lines = [
        f"excitation: {traj.duration:g} s = {traj.periods} × {traj.period:g} s period, {traj.harmonics} harmonics "
        f"(up to {traj.harmonics / traj.period:.3g} Hz), start pose {np.round(traj.start_pose, 4).tolist()}",
        f"  peaks: |v| {np.linalg.norm(samples.twist[:, :3], axis=1).max():.3f} m/s, "
        f"|a| {np.linalg.norm(samples.accel[:, :3], axis=1).max():.3f} m/s², "
        f"|ω| {np.linalg.norm(samples.twist[:, 3:], axis=1).max():.3f} rad/s, "
        f"|α| {np.linalg.norm(samples.accel[:, 3:], axis=1).max():.3f} rad/s², "
        f"excursion ±{np.abs(pos).max(axis=0).round(3).tolist()} m",
        f"  log det M = {log_det(information):.2f}, condition number (parameters scaled to unit diagonal) "
        f"{_scaled_condition(information):.3g}",
        "  predicted 1σ (regressor parameters, about the flange):",
    ]
    std = predicted_std(information)
    for name, unit, s in zip(PARAMETER_NAMES, PARAMETER_UNITS, std):
        lines.append(f"    {name:<4} {s:.3e} {unit}")
    if params is not None:
        u = user_std(information, params)
        lines.append("  predicted 1σ of the user-facing values (at the configured body):")
        lines.append(f"    mass {u.mass_std * 1e3:.3f} g, CoM [" + ", ".join(f"{1e3 * c:.4f}" for c in u.com_std) + "] mm")
        lines.append("    inertia about the CoM [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] = [" + ", ".join(
            f"{u.inertia_std[i, j]:.2e}" for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))) + "] kg·m²")
    return "\n".join(lines)


def _scaled_condition(information: np.ndarray) -> float:
    import numpy as np

    d = np.sqrt(np.clip(np.diag(information), 1e-300, None))
    return float(np.linalg.cond(information / np.outer(d, d)))


def _command_line(args: argparse.Namespace, traj_file: Path | None) -> str:
    parts = ["ident", "excite", "--rate", str(args.rate), "--limits", str(args.limits), "--settle", f"{args.settle:g}"]
    if traj_file is not None:
        parts += ["--trajectory", str(traj_file)]
    else:
        parts += ["--duration", f"{args.duration:g}", "--harmonics", str(args.harmonics),
                  "--max-rotation", f"{args.max_rotation:g}", "--seed", str(args.seed)]
    parts += ["--robot", args.robot] if args.robot else (["--scenario", str(args.scenario)] if args.scenario else [])
    return shlex.join(parts)


def run(args: argparse.Namespace) -> int:
    """Design or load, preflight, (save,) execute and log: :func:`_check_outputs`, :func:`_trajectory`,
    :func:`_preflight_and_show`, then :func:`_execute` unless it is a dry run."""
    from control.config import load_robot_limits, load_scenario
    from control.logs import utc_stamp
    from ident.design import design_information
    from trajectories.ur10e import UR10eModel

    if args.view:
        from control.view.cli_args import check_view_arguments

        check_view_arguments(args)
    if not 1 <= args.harmonics <= 40:
        return _error(f"--harmonics must be between 1 and 40, got {args.harmonics}")
    out = args.out or Path("logs") / f"excite-{utc_stamp()}.csv"
    _check_outputs(args, out)
    limits = load_robot_limits(args.limits)
    scenario = load_scenario(args.scenario) if args.scenario else (None if args.robot else load_scenario())
    sensor = _design_sensor(scenario)
    model = UR10eModel()
    traj = _trajectory(args, limits, sensor, model)
    if isinstance(traj, int):
        return traj
    information = design_information(traj, sensor.force_noise_std, sensor.torque_noise_std, float(args.rate))
    params = scenario.payload if scenario is not None else None
    print(format_design(traj, information, params, float(args.rate)))
    report = _preflight_and_show(args, traj, limits, information, model)
    if args.dry_run:
        print("dry run: preflight passed; nothing moved")
        return 0
    return _execute(args, traj, report, limits, scenario, sensor, information, out)


def _check_outputs(args: argparse.Namespace, out: Path) -> None:
    """Every path the command would write, checked before anything is designed or moves."""
    from control.logs import meta_path

    if not args.dry_run:
        check_output_path(out, "--out", suffixes=(".csv",), refuse_existing="choose another --out or remove it")
        check_output_path(meta_path(out), "--out's sidecar", refuse_existing="choose another --out or remove it")
    if args.save_trajectory is not None:  # before the optimisation, not after it
        check_output_path(args.save_trajectory, "--save-trajectory")


def _design_sensor(scenario: Any) -> Any:
    """The sensor noise the design is weighted with: the scenario's, or the paper's when it has none."""
    from control.config import SensorModel

    sensor = scenario.sensor if scenario is not None else SensorModel()
    if not (sensor.force_noise_std > 0.0 and sensor.torque_noise_std > 0.0):
        # A noiseless scenario has no natural weighting; design for the paper's noise instead.
        print(f"{PROG}: the scenario's sensor noise is zero; the design is weighted with the paper's "
              f"{SensorModel().force_noise_std} N / {SensorModel().torque_noise_std} N·m", file=sys.stderr)
        sensor = SensorModel()
    return sensor


def _trajectory(args: argparse.Namespace, limits: Any, sensor: Any, model: Any) -> Any:
    """The excitation: loaded from ``--trajectory`` and checked against the limits' start, or optimised; an exit
    code (after its one line) when it cannot be had."""
    import numpy as np

    from ident.design import DesignOptions, ExcitationLimits, optimise_excitation
    from ident.excitation_file import load_excitation

    if args.trajectory is not None:
        try:
            traj = load_excitation(args.trajectory)
        except ValueError as exc:
            return _error(str(exc))
        if args.duration is not None and abs(args.duration - traj.duration) > 1e-9:
            return _error(f"{args.trajectory} lasts {traj.duration:g} s, not --duration {args.duration:g} s "
                          "(omit --duration to run the file as it is)")
        if not np.allclose(traj.start_q, limits.home_q, atol=1e-6):
            return _error(f"{args.trajectory} starts at joints {np.round(traj.start_q, 4).tolist()} rad, but the "
                          f"limits file's home_q is {np.round(limits.home_q, 4).tolist()} rad")
        return traj
    args.duration = args.duration if args.duration is not None else DEFAULT_DURATION_S
    exc_limits = ExcitationLimits.from_robot(limits, max_rotation=math.radians(args.max_rotation))
    options = DesignOptions(harmonics=args.harmonics, seed=args.seed)
    progress = None if args.quiet else (lambda msg: print(f"{PROG}: {msg}", file=sys.stderr))
    try:
        design = optimise_excitation(args.duration, exc_limits, sensor.force_noise_std, sensor.torque_noise_std,
                                     rate_hz=float(args.rate), start_q=limits.home_q, options=options,
                                     model=model, progress=progress)
    except RuntimeError as exc:
        return _error(f"no excitation design within the limits: {exc}")
    print(f"optimised in {design.solve_time_s:.1f} s: log det {design.log_det_initial:.2f} (initial guess) -> "
          f"{design.log_det:.2f}")
    return design.trajectory


def _preflight_and_show(args: argparse.Namespace, traj: Any, limits: Any, information: Any, model: Any) -> Any:
    """The preflight report at the control rate; the trajectory saved (``--save-trajectory``) and shown
    (``--view``) once it passed."""
    from ident.design import predicted_std
    from ident.excitation_file import save_excitation
    from ident.regressor import PARAMETER_NAMES
    from trajectories.limits import PreflightError
    from trajectories.preflight import preflight

    try:
        report = preflight(traj, limits, float(args.rate), model=model)
    except PreflightError as exc:
        raise PreflightError(f"excitation: {exc}") from None
    if args.save_trajectory is not None:
        traj.metadata.setdefault("predicted_std", {n: float(s) for n, s in zip(PARAMETER_NAMES,
                                                                                predicted_std(information))})
        print(f"trajectory saved to {save_excitation(traj, args.save_trajectory)}")
    if args.view:
        from control.view.preflight_view import confirm_start, show_preflight

        view, player = show_preflight([("excitation", report)], limits, args.view_host, args.view_port,
                                      args.view_allow_remote)
        try:
            confirm_start(view.url, args.view_linger, "close the view" if args.dry_run else "start the excitation")
        finally:
            player.close()
            view.stop()
    return report


def _execute(args: argparse.Namespace, traj: Any, report: Any, limits: Any, scenario: Any, sensor: Any,
             information: Any, out: Path) -> int:
    """Run the checked excitation on the robot (or the simulator) and log it with its design."""
    from control.logs import meta_path
    from control.robot.registry import open_robot
    from ident.design import log_det, predicted_std
    from ident.regressor import PARAMETER_NAMES
    from ident.sweep import execute_sweep

    std = predicted_std(information)
    meta = {
        "produced_by": "ident excite",
        "command": _command_line(args, args.trajectory or args.save_trajectory),
        "argv": list(sys.argv),
        "kind": "excitation",
        "duration_s": traj.duration,
        "sweep": traj.describe(),
        "design": {
            "criterion": "max log det of the noise-weighted information matrix (10 inertial + 6 bias)",
            "noise_std": {"force_N": sensor.force_noise_std, "torque_Nm": sensor.torque_noise_std},
            "log_det": log_det(information),
            "predicted_std": {n: float(s) for n, s in zip(PARAMETER_NAMES, std)},
        },
        "limits_file": str(args.limits),
        "scenario_file": str(args.scenario) if args.scenario else None,
        "trajectory_file": str(args.trajectory) if args.trajectory else None,
    }
    robot = open_robot(args.robot, scenario, rate_hz=float(args.rate), realtime=args.realtime)
    try:
        outcome = execute_sweep(robot, traj, report, limits, out, meta, settle_s=args.settle,
                                progress=not args.quiet, label="excitation")
    finally:
        robot.disconnect()
    if not outcome.ok:
        print(f"{PROG}: {outcome.status}: {outcome.reason}; {outcome.stop_line}; {outcome.samples} samples kept in "
              f"{outcome.log_path} (reason in {meta_path(outcome.log_path)})", file=sys.stderr)
        return outcome.exit_code
    print(f"{outcome.log_path}  ({outcome.samples} samples, excitation {traj.duration:g} s at {args.rate} Hz; "
          f"sidecar {meta_path(outcome.log_path).name}); next: ident fit --method wls {outcome.log_path}")
    return 0
