"""``control validate LOG [--report DIR] [--json]``: the paper's coast-phase validation of a `control run` log."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from control.cli.common import number

HELP = """\
Validate a `control run` log (simulator or real robot) as in the paper's Section 3:
coasts from the force confirmation counter (>= 1 s), Simulation A (controller replica, RMS must be 0 mm),
Simulation B (rigid body restarted from the robot's velocity at coast entry) and Eq. 17, per-coast speed RMS
(mm/s) and correlation, residual force (N) and torque (N·m), coast-entry velocity in the TCP frame (mm/s),
rotation robot vs model (°), servo tracking (mm, °), brake activations; push phase (impulse N·s ± 1σ, momentum
error %, rotation error °) against the external wrench estimated from the reading, the payload and the motion,
and against the simulator's ground truth when the log has it. Contacts, a chaser's strikes (when the sidecar has
the chaser's reference, or with --chaser-speed): impulse, momentum change, apparent restitution, energy, peak force,
duration, and against the free-body reference when the sidecar carries one.
Prints a summary; --report DIR writes report.md, metrics.json and figures; --json prints one JSON object.
Notes about what could not be computed go to stderr."""




def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("validate", help="coast-phase validation of a controller log, as a report",
                              description=HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", metavar="LOG", help="a CSV log written by `control run` (its .meta.yaml beside it)")
    p.add_argument("--report", metavar="DIR", help="write report.md, metrics.json and the PNG figures into DIR")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the report already in --report DIR (without it such a folder is refused)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object on stdout: coasts, rotation, tracking, brake_activations")
    p.add_argument("--payload", metavar="FILE",
                   help="mock-up config (ident fit's output: payload and its uncertainty) for the push phase's estimate "
                        "of the external wrench (default: the config in the log's sidecar)")
    p.add_argument("--min-coast", type=number("--min-coast", lo=0.0, unit="s"), default=1.0, metavar="S",
                   help="shortest coast kept, in seconds (default 1.0, the paper's)")
    p.add_argument("--chaser-speed", type=number("--chaser-speed", lo=0.0, lo_open=True, unit="m/s"), metavar="M/S",
                   help="the chaser's approach speed (m/s) for the contacts' apparent restitution (default: the "
                        "sidecar's chaser, if any)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from control.analysis.report import REPORT_FILES, run_validation, text_summary, write_report
    from control.analysis.validation import metrics
    from control.cli.common import check_output_path
    from control.config import load_mockup

    if args.report:
        check_output_path(args.report, "--report", folder=True)
        held = [name for name in REPORT_FILES if (Path(args.report) / name).exists()]
        if held and not args.overwrite:
            from control.errors import OutputPathError

            raise OutputPathError(f"--report {args.report}: already holds a report ({', '.join(held)}) that would "
                                  "be overwritten; choose another folder, or pass --overwrite to replace it")
    if args.payload:
        load_mockup(args.payload)  # a bad --payload is one line and exit 2 before anything is read or written

    loaded, result = run_validation(args.log, min_coast_s=args.min_coast, payload_file=args.payload)
    for note in result.notes:
        print(f"control validate: note: {note}", file=sys.stderr)
    from control.analysis.contacts import chaser_contacts, contacts_summary

    contacts = chaser_contacts(loaded.log, loaded.payload, loaded.log.meta, args.chaser_speed)
    report_path = write_report(loaded, result, args.report, contacts) if args.report else None
    if args.json:
        from control.logs import finite_plain

        print(json.dumps(finite_plain({**metrics(result), **({"contacts": contacts} if contacts is not None else {})})))
    else:
        print(text_summary(result))
        if contacts is not None:
            print(contacts_summary(contacts))
        if report_path is not None:
            print(f"report: {report_path}")
    if args.json and report_path is not None:
        print(f"control validate: report written to {report_path}", file=sys.stderr)
    return 0
