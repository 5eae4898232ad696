"""A chaser's contact on the emulated target over a grid, through the user's commands only.

For every cell (contact stiffness K × approach speed v × extra servo delay) and mode, the script writes a scenario
(configs/scenarios/contact_probe_x.yaml with the cell's K, v, damping ratio 0.1 against the true mock-up, and
``servo.extra_delay_s``) and a config (configs/mockup.yaml as shipped for paper mode; improved mode with ``inertial_compensation: true``; the contact
mode with ``contact_emulation: true``, told the cell's contact as a user knows their docking interface:
``contact_stiffness``, ``contact_damping``, ``contact_friction``, the face's ``contact_normal`` and
``contact_point``, on a target that floats free: no damping, no decay),
runs ``control run --scenario … --config … --duration 2.5``, then ``control validate LOG --json`` and prints the
``contacts`` section's figures: restitution against the free-body reference's, momentum error, energy ratio, the
physical peak force on the mock-up and the emulated body's against the reference's, repeated contacts, and the run's
exit code (3 = a fault stop, e.g. a protective stop). A figure of restitution vs delay per mode
(K = 1e4 N/m, v = 50 mm/s) goes to ``--figure``.

    python benchmarks/contact.py                    # the whole grid, paper and improved modes
    python benchmarks/contact.py --cells corners    # the stiffest contact at the largest delay, and its opposite
    python benchmarks/contact.py --margins          # the contact mode's stability margin per stiffness and delay
    python benchmarks/contact.py --modes contact --rate 500   # the contact mode at RTDE's 500 Hz
    python benchmarks/contact.py --modes contact --stiffness 3e4 --no-offset   # the stiffest row only

Then the off-CoM scenario (contact_probe_offset.yaml, with friction) in each mode, with the angular momentum error.

Goals (contact mode): |e − e_ref| ≤ 0.05, momentum error ≤ 5 %, peak force
≤ 1.5× the reference's, no repeated contact where the reference has none, no protective stop.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "configs" / "scenarios" / "contact_probe_x.yaml"
OFFSET = ROOT / "configs" / "scenarios" / "contact_probe_offset.yaml"
CONFIG = ROOT / "configs" / "mockup.yaml"
STIFFNESS = (3.0e3, 1.0e4, 3.0e4)  # N/m
SPEED = (0.02, 0.05, 0.10)  # m/s
DELAY = (0.0, 0.02, 0.04)  # s
MODES = ("paper", "improved", "contact")
ZETA = 0.1
DURATION_S = 2.5
RATE_HZ = 125.0  # the paper's control rate; --rate 500 for RTDE's native one


def cell_scenario(stiffness: float, speed: float, delay: float) -> dict[str, Any]:
    """contact_probe_x with the cell's contact and servo delay (damping for ζ = 0.1 with the true mass)."""
    data = yaml.safe_load(SCENARIO.read_text())
    mass = float(data["payload"]["mass"])
    data["chaser"].update(stiffness=stiffness, speed=speed, damping=2.0 * ZETA * math.sqrt(stiffness * mass))
    data["servo"] = {"extra_delay_s": delay}
    data["name"] = f"contact_K{stiffness:g}_v{speed:g}_d{delay:g}"
    return data


def interface(scenario: dict[str, Any]) -> tuple[list[float], list[float]]:
    """The docking interface as its user knows it, in ``{T}``: the direction the chaser pushes the mock-up and the
    point it strikes (from the scenario's geometry at ``initial_q``, as from a CAD model)."""
    from control.config import load_scenario
    from trajectories.ur10e import UR10eModel

    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        yaml.safe_dump(scenario, f)
    sc = load_scenario(f.name)
    Path(f.name).unlink()
    rot, origin = UR10eModel().fk(sc.initial_q)
    ch = sc.chaser
    face = origin + rot @ sc.payload.com + ch.offset - ch.face_distance * ch.direction
    return (rot.T @ ch.direction).round(12).tolist(), (rot.T @ (face - origin)).round(12).tolist()


def mode_config(mode: str, scenario: dict[str, Any]) -> dict[str, Any]:
    """configs/mockup.yaml as shipped (paper), with inertial compensation (improved), or the contact mode told the
    cell's contact (K̂ = K, D̂ = D, μ̂ = μ, the face's normal and point) on a target that floats free (no damping,
    no decay: a docking target)."""
    data = yaml.safe_load(CONFIG.read_text())
    ctrl = data["controller"]
    if mode in ("improved", "contact"):
        ctrl.update(inertial_compensation=True, ema_reset_unconfirmed=False)
    if mode == "contact":
        chaser = scenario["chaser"]
        normal, point = interface(scenario)
        ctrl.update(contact_emulation=True, contact_stiffness=chaser["stiffness"], contact_damping=chaser["damping"],
                    contact_friction=chaser["friction"], contact_normal=normal, contact_point=point,
                    translational_damping=0.0, translational_decay=1.0, rotational_decay=1.0)
    return data


def run_cell(work: Path, stiffness: float, speed: float, delay: float, mode: str,
             base: dict[str, Any] | None = None) -> dict[str, Any]:
    """One ``control run`` + ``control validate --json``: the first contact's figures and the run's exit code
    (``base``: a whole scenario to run as it is instead of a grid cell)."""
    tag = f"K{stiffness:g}_v{speed:g}_d{delay:g}_{mode}" if base is None else f"{base['name']}_{mode}"
    scenario, config, log = work / f"{tag}.scenario.yaml", work / f"{tag}.config.yaml", work / f"{tag}.csv"
    cell = cell_scenario(stiffness, speed, delay) if base is None else base
    scenario.write_text(yaml.safe_dump(cell))
    config.write_text(yaml.safe_dump(mode_config(mode, cell)))
    control = [sys.executable, "-c", "from control.cli import main; raise SystemExit(main())"]
    run = subprocess.run([*control, "run", "--scenario", str(scenario), "--config", str(config), "--duration",
                          str(DURATION_S), "--rate", f"{RATE_HZ:g}", "--log", str(log), "--quiet"],
                         capture_output=True, text=True)
    row: dict[str, Any] = {"K": stiffness, "v": speed, "delay": delay, "mode": mode, "exit": run.returncode}
    if not log.exists():
        return row
    out = subprocess.run([*control, "validate", str(log), "--json"], capture_output=True, text=True)
    contacts = json.loads(out.stdout).get("contacts", {}) if out.returncode == 0 else {}
    events = contacts.get("events", [])
    row["repeated"] = contacts.get("repeated_contacts")
    row["reference_repeated"] = contacts.get("reference_repeated_contacts")
    if events:
        ev = events[0]
        ref_peak = ev.get("reference_peak_force")
        row.update(e=ev.get("restitution"), e_ref=ev.get("reference_restitution"),
                   momentum_pct=ev.get("momentum_error_pct"), angular_pct=ev.get("angular_momentum_error_pct"),
                   energy_ratio=ev.get("energy_ratio"),
                   peak_ratio=ev["peak_force"] / ref_peak if ref_peak else None,
                   emulated_peak_ratio=ev["emulated_peak_force"] / ref_peak if ref_peak else None)
    return row


def goals(rows: list[dict[str, Any]]) -> dict[str, str]:
    """The contact mode's goals over its rows: how many cells meet each."""
    rows = [r for r in rows if r["mode"] == "contact"]
    checks = {
        "|e − e_ref| ≤ 0.05": lambda r: r.get("e") is not None and abs(r["e"] - r["e_ref"]) <= 0.05,
        "momentum error ≤ 5 %": lambda r: r.get("momentum_pct") is not None and r["momentum_pct"] <= 5.0,
        "no repeated contact the reference lacks": lambda r: (r.get("repeated") or 0) <= (r.get("reference_repeated") or 0),
        "emulated peak ≤ 1.5× reference": lambda r: r.get("emulated_peak_ratio") is not None and r["emulated_peak_ratio"] <= 1.5,
        "physical peak ≤ 1.5× reference": lambda r: r.get("peak_ratio") is not None and r["peak_ratio"] <= 1.5,
        "no fault stop": lambda r: r["exit"] == 0,
    }
    return {name: f"{sum(1 for r in rows if ok(r))}/{len(rows)}" for name, ok in checks.items()}


def margins() -> None:
    """The contact mode's stability margin (``contact_margin``: the range of K/K̂ the loop stays stable over) at
    each grid stiffness and extra delay, for the shipped controller at 125 Hz and the true mock-up's mass."""
    import dataclasses

    from control.config import load_mockup
    from control.law.push_phase.stability import ServoModel, contact_margin

    cfg = load_mockup()
    mass = float(yaml.safe_load(SCENARIO.read_text())["payload"]["mass"])
    print("stability margin of the contact mode, K/K̂ (damping in proportion):")
    print("K N/m    " + "".join(f"extra {1e3 * d:g} ms      " for d in DELAY))
    for k in STIFFNESS:
        p = dataclasses.replace(cfg.controller, contact_stiffness=k, contact_damping=2.0 * ZETA * math.sqrt(k * mass))
        cells = []
        for d in DELAY:
            lo, hi = contact_margin(p, mass, dataclasses.replace(ServoModel.from_params(p), extra_delay_s=d))
            cells.append(f"[{lo:.2f}, {hi:.2f}]     ")
        print(f"{k:<8g} " + "".join(cells))


def _fmt(x: Any, spec: str) -> str:
    return "—" if x is None else format(x, spec)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cells", choices=("all", "corners"), default="all")
    ap.add_argument("--stiffness", type=float, default=None, help="only the grid's cells of this K, N/m (e.g. 3e4)")
    ap.add_argument("--no-offset", action="store_true", help="skip the off-CoM scenario")
    ap.add_argument("--margins", action="store_true", help="print the contact mode's stability margins and stop")
    ap.add_argument("--rate", type=float, default=125.0, help="control rate of the runs, Hz (125, the paper's, or 500)")
    ap.add_argument("--modes", default=",".join(MODES), help="comma-separated: paper, improved, contact")
    ap.add_argument("--figure", type=Path, default=None, help="PNG of restitution vs delay per mode")
    args = ap.parse_args(argv)
    global RATE_HZ
    RATE_HZ = args.rate
    if args.margins:
        margins()
        return 0
    cells = (list(itertools.product(STIFFNESS, SPEED, DELAY)) if args.cells == "all"
             else [(STIFFNESS[-1], SPEED[-1], DELAY[-1]), (STIFFNESS[0], SPEED[0], DELAY[0])])
    if args.stiffness is not None:
        cells = [c for c in cells if c[0] == args.stiffness]
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    rows = []
    print("K N/m    v mm/s  delay ms  mode      e      e_ref  |Δe|   momentum %  energy  peak/ref  emulated/ref  "
          "repeated  exit")
    with tempfile.TemporaryDirectory() as tmp:
        for (k, v, d), mode in itertools.product(cells, modes):
            r = run_cell(Path(tmp), k, v, d, mode)
            rows.append(r)
            de = None if r.get("e") is None or r.get("e_ref") is None else abs(r["e"] - r["e_ref"])
            print(f"{k:<8g} {1e3 * v:<7g} {1e3 * d:<9g} {mode:<9} {_fmt(r.get('e'), '6.3f')} "
                  f"{_fmt(r.get('e_ref'), '6.3f')} {_fmt(de, '6.3f')} {_fmt(r.get('momentum_pct'), '10.1f')}  "
                  f"{_fmt(r.get('energy_ratio'), '6.2f')}  {_fmt(r.get('peak_ratio'), '7.2f')}  "
                  f"{_fmt(r.get('emulated_peak_ratio'), '11.2f')}  "
                  f"{_fmt(r.get('repeated'), '>8')}  {r['exit']}", flush=True)
    if "contact" in modes:
        print("\ncontact mode, cells meeting each goal:")
        for name, count in goals(rows).items():
            print(f"  {name}: {count}")
    if args.no_offset:
        return 0
    print("\noff the CoM (configs/scenarios/contact_probe_offset.yaml as it is):")
    print("mode      e      e_ref  momentum %  angular %  energy  peak/ref  emulated/ref  repeated  exit")
    base = yaml.safe_load(OFFSET.read_text())
    with tempfile.TemporaryDirectory() as tmp:
        for mode in modes:
            ch = base["chaser"]
            r = run_cell(Path(tmp), ch["stiffness"], ch["speed"], 0.0, mode, base)
            print(f"{mode:<9} {_fmt(r.get('e'), '6.3f')} {_fmt(r.get('e_ref'), '6.3f')} "
                  f"{_fmt(r.get('momentum_pct'), '10.1f')} {_fmt(r.get('angular_pct'), '10.1f')}  "
                  f"{_fmt(r.get('energy_ratio'), '6.2f')}  {_fmt(r.get('peak_ratio'), '7.2f')}  "
                  f"{_fmt(r.get('emulated_peak_ratio'), '11.2f')}  {_fmt(r.get('repeated'), '>8')}  {r['exit']}",
                  flush=True)
    if args.figure is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(5, 3.5))
        for mode in modes:
            sel = [r for r in rows if r["mode"] == mode and r["K"] == 1.0e4 and r["v"] == 0.05 and r.get("e") is not None]
            ax.plot([1e3 * r["delay"] for r in sel], [r["e"] for r in sel], "o-", label=mode)
        ref = [r for r in rows if r["K"] == 1.0e4 and r["v"] == 0.05 and r.get("e_ref") is not None]
        if ref:
            ax.axhline(ref[0]["e_ref"], color="k", ls="--", label="free-body reference")
        ax.set_xlabel("extra servo delay (ms)")
        ax.set_ylabel("restitution e")
        ax.set_title("K = 1e4 N/m, v = 50 mm/s")
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.figure, dpi=110)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
