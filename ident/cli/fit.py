"""``ident fit``: mass, CoM and full inertia from sweep logs (and b_t, λ_t, λ_r from coasts) into the config."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path
from typing import Any

from configs import DEFAULT_MOCKUP
from control.cli.common import check_output_path, number, positive_number
from ident.options import METHODS, WRENCH_CHOICES
from trajectories.numerics.defaults import DEFAULT_CUTOFF_HZ

DESCRIPTION = """\
Fit the mock-up's inertial parameters to identification sweep logs (ur_rtde column names; the project's own logs
or plain ur_rtde recordings) and write them, with 1σ uncertainties and provenance, to the mock-up config.

Sensor model: wrench (world axes, about the TCP) = Y(R, a_o, ω, α)·π + bias (constant in the sensor frame) + noise,
π = the 10 inertial parameters about the flange. Motion comes from the logged actual pose/speed through a zero-phase
low-pass filter (also applied to the wrench).

methods:
  paper       the paper's Section 2.2: mass by WLS of F = −m·a, CoM by τ = r × F, diagonal inertia per axis
  wls         all 10 inertial + 6 bias parameters jointly, noise-weighted, with standard errors
  consistent  (default) the same cost over physically consistent bodies only (CasADi)

Controller logs (force_counter, model_velocity_* columns) and --coast logs give b_t, λ_t, λ_r from coasts.
"""


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("fit", help="inertial parameters (and damping) from logs into configs/mockup.yaml",
                              description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("logs", nargs="*", metavar="LOG", help="sweep logs (CSV); controller logs are used for damping")
    p.add_argument("--coast", nargs="+", default=[], metavar="LOG", help="controller logs with coasts (damping fit)")
    p.add_argument("--validate", nargs="+", default=[], metavar="LOG",
                   help="held-out sweep logs, not fitted: each is predicted from the fit (with its own sensor bias) "
                        "and scored per channel (NRMSE, R²); one predicted worse than a constant is flagged")
    p.add_argument("--method", choices=METHODS, default="consistent", help="estimator (default: consistent)")
    p.add_argument("--wrench", choices=WRENCH_CHOICES, default="auto",
                   help="wrench column (auto: ft_raw_wrench if present, else actual_TCP_force)")
    p.add_argument("--motion", choices=("actual", "commanded"), default="actual",
                   help="motion source: logged actual pose/speed (default), or the command (the paper's variant: "
                        "a sweep log's analytic commanded_* columns, else target_TCP_pose differentiated; it leads "
                        "the arm by the servo lag, which reads as a smaller mass)")
    p.add_argument("--cutoff", type=positive_number("--cutoff", "Hz"), default=DEFAULT_CUTOFF_HZ, metavar="HZ",
                   help=f"zero-phase low-pass cutoff for motion and wrench, Hz (default {DEFAULT_CUTOFF_HZ:g})")
    p.add_argument("--config", type=Path, metavar="FILE",
                   help="config whose controller section is kept (default: the --out file if it exists)")
    p.add_argument("--out", type=Path, default=DEFAULT_MOCKUP, metavar="FILE",
                   help=f"config to write (default {DEFAULT_MOCKUP}); the previous one is kept as FILE.bak")
    p.add_argument("--prior", type=Path, metavar="FILE", help="consistent method: a mock-up config to pull toward")
    p.add_argument("--prior-weight", type=number("--prior-weight", lo=0.0), default=1.0, metavar="W",
                   help="prior weight: W = 1 is one extra measurement with 1σ of 10 g, 1 kg·mm, 1e-3 kg·m² per "
                        "parameter (default 1; only with --prior)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout (messages go to stderr)")
    p.add_argument("--report", type=Path, metavar="DIR", help="write plots and a markdown summary into DIR")
    p.add_argument("--bias", choices=("shared", "per-log"), default="shared",
                   help="sensor bias (N, N·m, sensor frame): one for all logs (shared, default: sweeps zeroed at the "
                        "same pose) or one per log (per-log: recordings re-zeroed or drifted between logs; "
                        "wls/consistent only; --json's bias is then a list, one 6-vector per log)")
    p.add_argument("--sensor-correction", action="store_true",
                   help="also fit the sensor's systematic errors, jointly with the payload: Coulomb (N, N·m) and "
                        "viscous (N·s/rad) terms in each joint speed actual_qd and gravity-direction offsets (N, N·m) "
                        "in the sensor frame; written as controller.sensor_correction with apply: true, which "
                        "`control run` then subtracts from the reading (docs/how-it-works/identification.md)")
    p.add_argument("--dry-run", action="store_true", help="fit and print, but write no config")
    p.set_defaults(func=run)


def _command_line(args: argparse.Namespace) -> str:
    """The fit as a command line, for provenance (rebuilt from the options, so it is right in-process too)."""
    parts = ["ident", "fit", *args.logs]
    if args.coast:
        parts += ["--coast", *args.coast]
    parts += ["--method", args.method, "--wrench", args.wrench, "--motion", args.motion, "--cutoff", f"{args.cutoff:g}",
              "--out", str(args.out)]
    if args.config:
        parts += ["--config", str(args.config)]
    if args.prior:
        parts += ["--prior", str(args.prior), "--prior-weight", f"{args.prior_weight:g}"]
    if args.bias != "shared":
        parts += ["--bias", args.bias]
    if args.validate:
        parts += ["--validate", *args.validate]
    if args.sensor_correction:
        parts.append("--sensor-correction")
    return " ".join(shlex.quote(str(p)) for p in parts)


def run(args: argparse.Namespace) -> int:
    from control.logs import LogError
    from ident.fit import FitOptions, run_fit
    from ident.config_out import build_config, json_summary, text_summary, write_config

    if not args.logs and not args.coast:
        raise LogError("ident fit", "no logs given", "name sweep logs (and/or --coast LOG...)")
    if args.prior is not None and args.method != "consistent":
        raise LogError("--prior", "only the consistent method takes a prior", "add --method consistent")
    if args.bias == "per-log" and args.method == "paper":
        raise LogError("--bias per-log", "the paper method fits its own offsets per sweep",
                       "use --method wls or consistent, or drop --bias")
    if not args.prior_weight >= 0:
        raise LogError("--prior-weight", f"must be ≥ 0, got {args.prior_weight:g}")
    # Every output checked before the fit: a fit can take a minute, and nothing may be written when one is bad.
    if not args.dry_run:
        check_output_path(args.out, "--out", suffixes=(".yaml", ".yml"),
                          not_one_of=[*args.logs, *args.coast, *args.validate])
    if args.report is not None:
        check_output_path(args.report, "--report", folder=True)
    options = FitOptions(
        logs=[Path(p) for p in args.logs], coast_logs=[Path(p) for p in args.coast], method=args.method,
        wrench=args.wrench, motion=args.motion, cutoff_hz=args.cutoff, config=args.config, out=args.out,
        prior=args.prior, prior_weight=args.prior_weight if args.prior is not None else 0.0,
        keep_arrays=args.report is not None, bias=args.bias, report=args.report,
        validate_logs=[Path(p) for p in args.validate], sensor_correction=args.sensor_correction,
    )
    result = run_fit(options)
    command = _command_line(args)
    cfg = build_config(result, command)
    backup = None
    if not args.dry_run:
        backup = write_config(args.out, cfg)
    if args.report is not None:
        from ident.report import write_report

        write_report(args.report, result)
    out_stream = sys.stderr if args.json else sys.stdout
    for line in result.warnings:
        print(line, file=sys.stderr)
    if args.json:
        print(json.dumps(json_summary(result)))
    print(text_summary(result), file=out_stream)
    if args.dry_run:
        print("dry run: no config written", file=out_stream)
    else:
        print(f"wrote {args.out}" + (f" (previous kept as {backup})" if backup else ""), file=out_stream)
    if args.report is not None:
        print(f"report in {args.report}", file=out_stream)
    return 0
