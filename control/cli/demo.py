"""``control demo [--out-dir DIR]``: the whole product in one go on the simulator.

1. ``ident sweep --protocol paper``: the paper's identification sweeps (translations along X, Y, Z, then rotations
   about X, Y, Z) on the default scenario, whose true mock-up differs from Table 1 (full inertia, CoM off-axis),
   and one more sweep held out of the fit (a rotation about Y, 10 deg at 0.4 Hz, into ``DIR/heldout/``).
2. ``ident fit --validate``: mass, CoM and inertia from the protocol's logs, written to ``DIR/mockup.yaml``; the
   held-out sweep is predicted from them and scored (NRMSE, R² per channel).
3. ``control run`` with the fitted config on a push scenario (``push_x`` by default) whose true mock-up is the
   same one the sweeps saw, so the emulator runs with what identification found.
4. ``control validate --report``: the coast-phase validation; the last line printed is the report's path.

Every stage is the ordinary CLI command, run in-process; each prints its own output under a stage banner.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence


from configs import DEFAULT_SCENARIO, ENGINES, SCENARIO_DIR
from control.cli.common import check_output_path, positive_number
from control.exit_codes import EXIT_BAD_INPUT

PROG = "control demo"
STAGES = 4
HELD_OUT_SWEEP = ("--axis", "y", "--rotation", "--amplitude", "10", "--frequency", "0.4", "--duration", "7.5")
"""The sweep ``control demo`` holds out of the fit: unlike every protocol sweep in axis, amplitude and frequency."""


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "demo", help="the whole product on the simulator: sweeps, ident fit, control run, control validate",
        description=__doc__.replace("``", "").strip(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out-dir", type=Path, metavar="DIR",
                   help="folder for every log, the fitted config and the report (default logs/demo-<UTC time>)")
    p.add_argument("--push", choices=("x", "y", "z"), default="x",
                   help="which push scenario to emulate: configs/scenarios/push_{x,y,z}.yaml (default x)")
    p.add_argument("--engine", choices=ENGINES, default="kinematic",
                   help="simulator engine: kinematic (the servo model, default) or mujoco (the dynamic arm: "
                        "finite joint stiffness, friction, MuJoCo's F/T sensor); docs/how-it-works/simulator.md")
    p.add_argument("--duration", type=positive_number("--duration", "s"), default=20.0, metavar="S",
                   help="control run time after the bias calibration, s (default 20)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the run log, fitted config and report of an earlier demo in --out-dir (its sweep "
                        "logs are reused either way); default: refuse")
    p.set_defaults(func=run)


def _missing(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is None
    except ModuleNotFoundError:
        return True


def _banner(i: int, title: str) -> float:
    print(f"\n=== [{i}/{STAGES}] {title}", flush=True)
    return time.perf_counter()


def _done(t0: float) -> None:
    print(f"    done in {time.perf_counter() - t0:.1f} s", flush=True)


def _stage_failed(i: int, title: str, code: int) -> int:
    print(f"{PROG}: stage {i}/{STAGES} ({title}) failed with exit code {code}; see the messages above", file=sys.stderr)
    return code or 1


def engine_scenario(path: Path, engine: str, out_path: Path) -> Path:
    """A copy of a scenario run on ``engine`` (plain YAML; validated when loaded)."""
    from control.config import write_yaml_atomic
    from control.yaml_io import load_yaml

    data = load_yaml(path, "scenario")
    data["engine"] = engine
    write_yaml_atomic(out_path, data, backup=False)
    return out_path


def push_scenario(push_path: Path, truth_path: Path, out_path: Path, engine: str | None = None) -> Path:
    """A copy of the push scenario whose true payload is the sweep scenario's, so identification and emulation
    face the same mock-up (on ``engine`` when given). Plain YAML merge; :func:`control.config.load_scenario`
    validates it when the run loads it."""
    from control.config import write_yaml_atomic
    from control.yaml_io import load_yaml

    push = load_yaml(push_path, "scenario")
    truth = load_yaml(truth_path, "scenario")
    push["payload"] = truth["payload"]
    if engine is not None:
        push["engine"] = engine
    push["name"] = f"{push.get('name', push_path.stem)}-demo"
    push["description"] = (f"{push_path.name} with the true mock-up of {truth_path.name} "
                           "(written by control demo so the run emulates the identified body)")
    write_yaml_atomic(out_path, push, backup=False)
    return out_path


def run(args: argparse.Namespace) -> int:
    from control.logs import meta_path, utc_stamp
    from control.cli import main as control_main
    from ident.cli import main as ident_main

    if not (math.isfinite(args.duration) and args.duration > 0.0):
        print(f"{PROG}: error: --duration must be a positive number of seconds, got {args.duration:g}",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    out = args.out_dir or Path("logs") / f"demo-{utc_stamp()}"
    sweeps_dir = out / "sweeps"
    held_out = out / "heldout" / "sweep-heldout-rotation-y.csv"
    config = out / "mockup.yaml"
    run_log = out / "run.csv"
    report = out / "report"
    push_file = SCENARIO_DIR / f"push_{args.push}.yaml"
    # Every flag and output checked before stage 1 writes anything.
    check_output_path(out, "--out-dir", folder=True)
    keep = None if args.overwrite else "choose another --out-dir, or pass --overwrite to replace it"
    for path in (config, run_log, meta_path(run_log)):
        check_output_path(path, "--out-dir", refuse_existing=keep)
    check_output_path(report, "--out-dir", folder=True)
    if report.is_dir() and any(report.iterdir()) and keep is not None:
        check_output_path(report / "report.md", "--out-dir", refuse_existing=keep)
    out.mkdir(parents=True, exist_ok=True)
    print(f"{PROG}: everything goes to {out}")

    def sweep() -> int:
        where = [] if args.engine == "kinematic" else [
            "--scenario", str(engine_scenario(DEFAULT_SCENARIO, args.engine, out / f"sweep-{args.engine}.yaml"))]
        if sweeps_dir.exists() and any(sweeps_dir.glob("*.csv")):
            print(f"    {sweeps_dir} already holds sweep logs: using them")
        else:
            code = ident_main(["sweep", "--protocol", "paper", "--out-dir", str(sweeps_dir), "--quiet", *where])
            if code:
                return code
        if held_out.is_file():
            print(f"    {held_out} exists: using it as the held-out sweep")
            return 0
        return ident_main(["sweep", *HELD_OUT_SWEEP, "--out", str(held_out), "--quiet", *where])

    def fit() -> int:
        logs = sorted(str(p) for p in sweeps_dir.glob("*.csv"))
        if not logs:
            print(f"{PROG}: no sweep logs in {sweeps_dir}", file=sys.stderr)
            return 2
        return ident_main(["fit", *logs, "--validate", str(held_out), "--out", str(config)])

    def emulate() -> int:
        if not push_file.is_file():
            print(f"{PROG}: missing scenario {push_file}", file=sys.stderr)
            return 2
        scenario = push_scenario(push_file, DEFAULT_SCENARIO, out / f"push_{args.push}-demo.yaml",
                                 None if args.engine == "kinematic" else args.engine)
        return control_main(["run", "--config", str(config), "--scenario", str(scenario), "--log", str(run_log),
                             "--duration", f"{args.duration:g}", "--quiet"] + (["--overwrite"] if args.overwrite else []))

    def validate() -> int:
        return control_main(["validate", str(run_log), "--report", str(report)])

    stages: list[tuple[str, str, Callable[[], int]]] = [
        ("ident.cli.sweep", "identification sweeps, the paper's protocol and one held out (ident sweep)", sweep),
        ("ident.cli.fit", f"inertial fit, validated on the held-out sweep (ident fit --validate → {config})", fit),
        ("control.cli.run", f"admittance control on push_{args.push} with the fitted config (control run)", emulate),
        ("control.cli.validate", "coast-phase validation (control validate --report)", validate),
    ]
    missing = [(i + 1, title, mod) for i, (mod, title, _) in enumerate(stages) if _missing(mod)]
    if missing:
        for i, title, mod in missing:
            print(f"{PROG}: stage {i}/{STAGES} ({title}) is not available yet: module {mod} is missing",
                  file=sys.stderr)
        return 2
    run_code = 0
    for i, (_, title, func) in enumerate(stages, start=1):
        t0 = _banner(i, title)
        code = func()
        if code and i == 3 and run_log.is_file():
            # The run stopped on a fault but kept its log (as it always does): validate what was recorded.
            print(f"{PROG}: the run stopped early (exit {code}); validating the samples it logged", file=sys.stderr)
            run_code = code
        elif code:
            return _stage_failed(i, title, code)
        _done(t0)
    print(f"\n{PROG}: finished{' (the run stopped early, see above)' if run_code else ''}; the validation report is")
    print(report / "report.md")
    return run_code


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m control.cli.demo`` entry (same as ``control demo``)."""
    from control.cli import main as control_main

    return control_main(["demo", *(argv or sys.argv[1:])])


if __name__ == "__main__":
    sys.exit(main())
