"""The improved push phase's claims on the paper's three tests, measured the user's way.

    python benchmarks/paper_claims.py [--keep DIR] [--seed 0] [--improved-speed 0.1]

Runs the user's commands only (this script tunes nothing), on the ``paper_hardware`` presets (the paper's pose,
hand-like raised-cosine pushes off the CoM, the MuJoCo arm, the realistic sensor):

1. ``ident sweep --protocol paper`` on ``ur10e_paper_hardware.yaml`` (its ``seed:`` set), then ``ident fit`` of the
   six logs with ``configs/mockup.yaml`` as the base config, as shipped and with ``--sensor-correction``
   (:func:`sensor_correction.identify`).
2. ``control characterize --rate 125`` at the paper's pose (``configs/robot_paper_pose.yaml``) on a copy of
   ``paper_hardware_push_x.yaml`` without its push, with the fitted config: the measured servo response and
   wrench–motion skew, written into a copy of the robot config that every ``control run`` below names
   (``--limits``): the improved mode's stability check and skew alignment use it.
3. Per test (Test 1 = ``paper_hardware_push_z``, 2 = ``_x``, 3 = ``_y``): ``control run`` (125 Hz, 5 s) and
   ``control validate --json``; the ground-truth ``push_phase`` entry (the emulated body against the target
   dynamics driven by the simulator's true external wrench): momentum error (%) and rotation RMS (°). Cases: paper
   mode (the fitted config), improved mode (the same with ``inertial_compensation: true``,
   ``ema_reset_unconfirmed: false``, every ``push_phase`` key as ``configs/mockup.yaml`` has it) and improved mode
   with the fitted sensor correction, each on the push as shipped and on the scaled push.

The scaled push: the shipped push with its duration multiplied by ``k = m·v / ‖J‖`` (``m`` the true mass, ``J`` the
push's impulse, ``v`` = ``--improved-speed``), so its faithful response ``‖J‖/m`` is ``v``; profile, peak force,
direction, point of application and start are kept. Why: the shipped pushes are calibrated so that paper mode, which
loses most of a push's momentum, enters the coast at the paper's speeds; their faithful response (0.45–1.1 m/s) is
above the controller's ``max_speed`` (0.2 m/s), which takes momentum away by design in any mode. The duration is
scaled, not the force, so the peak stays above the 2.5 N deadband as the hand's does (Test 3's 3.7 N would not).
No mode passes on force under the deadband, and a raised cosine of a small peak carries much of its impulse there
(Test 3: 3.7 N peak, 32 %; printed per push); the last case raises the peak to at least 4 deadbands and shortens the
push to keep the same impulse, to separate that from the rest.

Prints progress and one markdown table per test, the goals beside the improved rows. Does I/O: runs subprocesses,
writes into a temporary folder (or ``--keep DIR``), prints.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hardware_world import ROOT, SCENARIOS, _cli, _last_line, _write_yaml, scaled_push_copy, scenario_copy  # noqa: E402
from sensor_correction import identify, improved, run_case  # noqa: E402

TESTS = (("Test 1 (Z)", "paper_hardware_push_z"), ("Test 2 (X)", "paper_hardware_push_x"),
         ("Test 3 (Y)", "paper_hardware_push_y"))
ROBOT = ROOT / "configs" / "robot_paper_pose.yaml"
GOAL_MOMENTUM_PCT = 3.0
GOAL_ROTATION_DEG = 0.5
DURATION_S = 5.0  # after the bias calibration: the push starts ≈ 1.5 s in, push_fidelity's window ends 2 s after it
CASES = (  # (label, config key, scaled push)
    ("paper mode, push as shipped", "paper", False),
    ("paper mode, scaled push", "paper", True),
    ("improved mode, push as shipped", "improved", False),
    ("improved mode, scaled push", "improved", True),
    ("improved + sensor correction, push as shipped", "corrected", False),
    ("improved + sensor correction, scaled push", "corrected", True),
    ("improved + sensor correction, scaled push, peak ≥ 4× deadband", "corrected", "strong"),
)
STRONG_PEAK_DEADBANDS = 4.0  # the strong variant's least peak force, in force deadbands


def characterize(out: Path, config: Path) -> Path:
    """``control characterize`` at the paper's pose, on a push preset's arm and sensor without its push."""
    data = yaml.safe_load(scenario_copy("paper_hardware_push_x", out).read_text())
    data["pushes"] = []  # a push during the multisine would be read as servo response
    scenario = _write_yaml(data, out / "paper_hardware_no_push.yaml")
    robot = out / "robot_paper_pose_characterized.yaml"
    rc, stdout, err = _cli("control", "characterize", "--scenario", str(scenario), "--config", str(config),
                           "--limits", str(ROBOT), "--out", str(robot), "--rate", "125",
                           "--log-dir", str(out / "characterize"), "--quiet")
    if rc != 0:
        sys.exit(f"paper_claims: control characterize failed (exit {rc}): {_last_line(err)}")
    for line in stdout.strip().splitlines():
        print(f"  {line}", flush=True)
    return robot


def run_with_limits(scenario: Path, config: Path, robot: Path, log: Path) -> dict[str, Any]:
    """:func:`sensor_correction.run_case` with the characterized robot config named (``--limits``)."""
    limited = _write_yaml({**yaml.safe_load(scenario.read_text()), "robot_limits": str(robot)},
                          log.with_suffix(".scenario.yaml"))
    return run_case(limited, config, DURATION_S, log)


def verdict(case: str, r: dict[str, Any]) -> str:
    if not case.startswith("improved"):
        return ""
    m, rot = r.get("momentum_error_pct"), r.get("rotation_rms_deg")
    if m is None or rot is None:
        return "no figure"
    return (f"momentum {'met' if m <= GOAL_MOMENTUM_PCT else 'MISSED'}, "
            f"rotation {'met' if rot <= GOAL_ROTATION_DEG else 'MISSED'}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--keep", type=Path, metavar="DIR", help="keep logs and configs in DIR")
    ap.add_argument("--seed", type=int, default=0, help="the identification scenario's seed [0]")
    ap.add_argument("--improved-speed", type=float, default=0.1, metavar="M/S",
                    help="the scaled push's faithful response ‖J‖/m, m/s [0.1: half the 0.2 m/s max_speed]")
    args = ap.parse_args()
    if not 0.0 < args.improved_speed < 0.2:
        ap.error("--improved-speed must be in (0, 0.2) m/s: the controller's max_speed is 0.2 m/s")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.keep or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        print(f"identification on ur10e_paper_hardware.yaml (seed {args.seed})", flush=True)
        fits = identify(out, args.seed)
        print("control characterize --rate 125 at the paper's pose", flush=True)
        robot = characterize(out, fits["without"]["config"])
        configs = {"paper": fits["without"]["config"], "improved": improved(fits["without"]["config"], out),
                   "corrected": improved(fits["with"]["config"], out)}
        results: dict[str, Any] = {}
        for test, name in TESTS:
            deadband = float(yaml.safe_load(configs["paper"].read_text())["controller"]["force_deadband"])
            scaled, how = scaled_push_copy(name, out, args.improved_speed, deadband)
            strong, how_strong = scaled_push_copy(name, out, args.improved_speed, deadband,
                                                  STRONG_PEAK_DEADBANDS * deadband)
            for h in how + how_strong:
                print(f"{test} {name}: push {h['peak_force_n']:.2f} N peak × {h['duration_s']:g} s = "
                      f"{h['impulse_n_s']:.3f} N·s (faithful {h['faithful_speed_m_s']:.2f} m/s); scaled to "
                      f"{h['scaled_peak_force_n']:.2f} N × {h['scaled_duration_s']:.3f} s = "
                      f"{h['scaled_impulse_n_s']:.3f} N·s; {h['under_deadband_pct']:.1f} % of it while the force "
                      f"is under the {deadband:g} N deadband", flush=True)
            results[test] = {"scaled": how, "strong": how_strong, "cases": {}}
            for index, (case, key, use_scaled) in enumerate(CASES):
                scenario = {False: SCENARIOS / f"{name}.yaml", True: scaled, "strong": strong}[use_scaled]
                tag = f"{key}_{'shipped' if use_scaled is False else 'scaled'}{index}"
                t1 = time.perf_counter()
                r = run_with_limits(scenario, configs[key], robot, out / f"{name}_{tag}.csv")
                results[test]["cases"][case] = r
                print(f"  {case}: {r.get('failure', '')} momentum {r.get('momentum_error_pct')} %, rotation "
                      f"{r.get('rotation_rms_deg')}° ({time.perf_counter() - t1:.0f} s wall)", flush=True)
        print(f"\n{time.perf_counter() - t0:.0f} s wall; identification seed {args.seed}; scaled pushes: faithful "
              f"response {args.improved_speed:g} m/s\n")
        print(f"| test | case | momentum error % | rotation RMS ° | goals (≤ {GOAL_MOMENTUM_PCT:g} %, "
              f"≤ {GOAL_ROTATION_DEG:g}°) |")
        print("| --- | --- | --- | --- | --- |")
        for test, _ in TESTS:
            for case, r in results[test]["cases"].items():
                m, rot = r.get("momentum_error_pct"), r.get("rotation_rms_deg")
                note = f" [{r['failure']}]" if "failure" in r else ""
                print(f"| {test} | {case} | {'–' if m is None else format(m, '.2f')} | "
                      f"{'–' if rot is None else format(rot, '.3f')} | {verdict(case, r)}{note} |")
        if args.keep:
            (out / "paper_claims.json").write_text(json.dumps(
                {"fits": {k: {kk: vv for kk, vv in v.items() if kk != "config"} for k, v in fits.items()},
                 "results": results}, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
