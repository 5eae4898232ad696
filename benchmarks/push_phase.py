"""Push-phase fidelity benchmark: the paper's mode against the improved mode on the simulator.

    python benchmarks/push_phase.py [--rate 125] [--quick] [--plot FILE.png] [--seeds N]
    python benchmarks/push_phase.py --estimate N [--hardware]     # only the estimated external wrench

1. The three push scenarios (``configs/scenarios/push_{x,y,z}.yaml``) as shipped, paper vs improved: momentum
   error, velocity and rotation RMS error during the push against the target dynamics (``control.analysis.push_fidelity``),
   and the coast-phase correlation of ``control.analysis.validation`` (Table 2). The scenarios carry the simulator's
   velocity-proportional residual force (``velocity_drag`` 8 N·s/m, the paper's residual sensor force), which no
   inertia compensation removes; the rows "improved + drag" add it back with the known coefficient, and the rows
   "(no drag)" run the same scenarios without it, to separate the two effects.
2. Sweeps inside and across the stability region (``control.law.push_phase``): push strength, push point (offset
   from the CoM: rotation) and the virtual/physical mass ratio. Each row gives the region's verdict (the
   closed-loop check, with its 30 % margin) and what the simulator did: ``diverged`` when the emulated body's
   speed grows after the push or oscillates (sign changes), or the run stops on a fault.

3. ``--estimate N``: the push phase measured against the external wrench estimated from the log
   (``control.analysis.push_estimate``) against the ground truth, over N seeds, paper mode: impulse difference
   (goal ≤ 2 %, ≤ 5 % on the paper_hardware presets with ``--hardware``), momentum-error difference (goal ≤ 2
   percentage points), the σ's coverage of the impulse difference along the push (goal ≥ 95 % within 1.96σ) and the
   rotation-RMS difference (goal ≤ 0.3°). "Ideal" is the push scenario without the velocity drag (or, identical,
   with it and ``residual_drag`` configured to it); the noise-free row is the method's systematic error.

The loop is the runner's (``control.runner``) sequence, driven here directly so that the virtual body, the
physical mock-up and the improved settings can differ (the sweep); the UR's payload is set to the physical one.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from control.law.conditioner import calibrate_bias  # noqa: E402
from control.law.controller import AdmittanceController
from control.robot.sim.backend import SimRobot  # noqa: E402
from control.law.push_phase.pipeline import PushPhasePipeline  # noqa: E402
from control.law.push_phase.settings import CompensationSettings
from control.law.push_phase.stability import min_stable_ratio, stability_report
from control.config import ControllerParams, Scenario, load_mockup, load_robot_limits, load_scenario  # noqa: E402
from control.logs import LogData  # noqa: E402
from control.payload import InertialParams  # noqa: E402
from control.analysis.push_fidelity import push_phase_section  # noqa: E402
from control.analysis.validation import validate  # noqa: E402

SCENARIOS = ("push_x", "push_y", "push_z")


def run(scenario: Scenario, params: ControllerParams, virtual: InertialParams, settings: CompensationSettings | None,
        rate: float, duration_s: float, check: bool = False,
        estimate_scale: float = 1.0) -> tuple[LogData, list[float], str]:
    """One run: UR payload = the scenario's (physical) mock-up, 0.5 s settle, bias, then the loop (as the runner).

    ``estimate_scale`` scales the mass and inertia the compensator believes the mock-up has (1.25: a 25 % over-estimate,
    inside the 30 % margin the region is drawn with)."""
    p = params.at_rate(rate) if abs(params.rate_hz - rate) > 1e-6 else params
    robot = SimRobot(scenario, rate_hz=rate)
    physical = scenario.payload
    robot.set_payload(physical.mass, physical.com.tolist())
    limits = load_robot_limits()
    robot.move_j(limits.home_q.tolist())
    samples = []
    settle = int(0.5 * rate)
    for k in range(settle + p.bias_samples):
        t0 = robot.init_period()
        st = robot.state()
        if k >= settle:
            samples.append(st.tcp_force.tolist())
        robot.wait_period(t0)
    bias = calibrate_bias(samples, p)
    st = robot.state()
    pose0 = st.tcp_pose.tolist()
    pipeline = None
    if settings is not None:
        believed = InertialParams(physical.mass * estimate_scale, physical.com, physical.inertia * estimate_scale)
        pipeline = PushPhasePipeline(virtual, p, physical=believed, settings=settings, check=check)
    ctrl = AdmittanceController(virtual, p, pose0, bias, push_phase=pipeline)
    cols: dict[str, list[Any]] = {k: [] for k in (
        "timestamp", "actual_TCP_pose", "actual_TCP_speed", "true_external_wrench", "wrench_unbiased",
        "force_counter", "wrench_filtered", "model_velocity", "model_angular_velocity", "model_pose", "brake_factor")}
    t_end = st.timestamp + duration_s
    reason = "completed"
    while True:
        t0 = robot.init_period()
        st = robot.state()
        if st.timestamp > t_end:
            break
        if st.protective_stopped:
            reason = "protective stop"
            break
        r = ctrl.step(st.tcp_force.tolist(), st.q.tolist(), st.qd.tolist())
        if not all(map(math.isfinite, r.pose)) or not limits.in_workspace(np.asarray(r.pose[:3])):
            reason = "left the workspace"
            break
        if not robot.servo_l(r.pose, 0.0, 0.0, 1.0 / rate, p.servo_lookahead, p.servo_gain):
            reason = "servo refused"
            break
        for k, v in (("timestamp", st.timestamp), ("actual_TCP_pose", st.tcp_pose), ("actual_TCP_speed", st.tcp_speed),
                     ("true_external_wrench", st.true_external_wrench), ("wrench_unbiased", r.unbiased),
                     ("force_counter", r.force_counter), ("wrench_filtered", r.filtered),
                     ("model_velocity", r.velocity), ("model_angular_velocity", r.angular_velocity),
                     ("model_pose", r.pose), ("brake_factor", r.brake_factor)):
            cols[k].append(v)
        robot.wait_period(t0)
    log = LogData.from_arrays(cols)
    return log, pose0, reason


def evaluate(log: LogData, virtual: InertialParams, params: ControllerParams, rate: float, pose0: list[float],
             coasts: bool = True) -> dict[str, Any]:
    p = params.at_rate(rate) if abs(params.rate_hz - rate) > 1e-6 else params
    out: dict[str, Any] = {}
    section = push_phase_section(log, virtual, p)
    push = section["pushes"][0] if section.get("pushes") else {}
    out.update({k: push.get(k) for k in ("momentum_error_pct", "velocity_rms_mm_s", "rotation_rms_deg",
                                         "robot_rotation_rms_deg", "target_rotation_deg")})
    if coasts:
        res = validate(log, virtual, p, pose0, rate)
        cors = [c.correlation for c in res.coasts if c.correlation is not None and math.isfinite(c.correlation)]
        out["coast_correlation"] = float(np.mean(cors)) if cors else None
        out["coast_v0_mm_s"] = float(res.coasts[0].v0_mm_s) if res.coasts else None
        out["coast_s"] = float(res.coasts[0].duration_s) if res.coasts else None
    v = log.vector("model_velocity")
    speed = np.linalg.norm(v, axis=1)
    out["peak_speed_mm_s"] = float(1e3 * speed.max()) if len(speed) else None
    return out


def diverged(log: LogData, reason: str, cap: float) -> tuple[bool, str]:
    """Growing or oscillating emulated body after the push, or a fault."""
    if reason != "completed":
        return True, reason
    w = log.vector("true_external_wrench")
    t = log.time
    on = np.flatnonzero(np.linalg.norm(w[:, :3], axis=1) > 0.05)
    if on.size == 0:
        return False, "no push"
    end = on[-1]
    v = log.vector("model_velocity")
    after = np.flatnonzero(t > t[end] + 0.5)
    if after.size < 10:
        return False, "short"
    s = np.linalg.norm(v[after], axis=1)
    u = v[end + 1] / max(np.linalg.norm(v[end + 1]), 1e-9)
    along = v[after] @ u
    flips = int(np.sum(np.diff(np.sign(along[np.abs(along) > 1e-3])) != 0))
    half = len(along) // 2
    first, last = float(np.max(np.abs(along[:half]))), float(np.max(np.abs(along[half:])))
    if flips > 2 and last > 0.5 * first:
        return True, f"oscillates ({flips} sign changes, not decaying)"
    if s[-1] > 1.05 * s[0] + 1e-3:
        return True, f"speed grows {1e3 * s[0]:.0f} → {1e3 * s[-1]:.0f} mm/s"
    if np.max(s) >= 0.999 * cap and s[-1] >= 0.99 * cap:
        return True, "held at the speed cap"
    return False, "rings, decays" if flips > 2 else ""


def fmt(x: Any, spec: str) -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def with_push(sc: Scenario, scale: float = 1.0, point: Any = None, drag: float | None = None,
              mass_scale: float = 1.0, duration_s: float | None = None) -> Scenario:
    pushes = tuple(dataclasses.replace(p, force=p.force * scale, point=None if point is None else np.asarray(point, float),
                                       duration_s=p.duration_s if duration_s is None else duration_s)
                   for p in sc.pushes)
    sensor = sc.sensor if drag is None else dataclasses.replace(sc.sensor, velocity_drag=drag)
    payload = InertialParams(sc.payload.mass * mass_scale, sc.payload.com, sc.payload.inertia * mass_scale)
    return dataclasses.replace(sc, pushes=pushes, sensor=sensor, payload=payload)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rate", type=float, default=125.0, help="control rate, Hz (default 125, the paper's)")
    ap.add_argument("--quick", action="store_true", help="fewer sweep points")
    ap.add_argument("--plot", metavar="PNG", help="write the sweep figure here")
    ap.add_argument("--sweeps-only", action="store_true", help="skip the scenario table")
    ap.add_argument("--seeds", type=int, default=0, metavar="N",
                    help="also split the improved mode's momentum error into its systematic part (noise-free sensor) "
                         "and the sensor noise's share over N seeds, against the closed-form noise floor")
    ap.add_argument("--estimate", type=int, default=0, metavar="N",
                    help="only the issue-16 table: the estimated external wrench against the truth over N seeds")
    ap.add_argument("--hardware", action="store_true",
                    help="with --estimate: also the paper_hardware_push_* presets (MuJoCo arm: slow)")
    args = ap.parse_args(argv)
    rate = args.rate
    if args.estimate > 0:
        estimate_table(rate, args.estimate, args.hardware)
        return 0
    cfg = load_mockup()
    params = cfg.controller
    virtual = cfg.payload
    improved = CompensationSettings.from_params(params)
    t_start = time.perf_counter()

    print(f"# Push phase, paper vs improved, simulator at {rate:g} Hz (improved: {improved})\n")
    print("| scenario | mode | momentum err (%) | velocity RMS (mm/s) | rotation RMS (°) | robot rot. RMS (°) "
          "| coast corr. | coast v0 (mm/s) | coast (s) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    rows = []
    for name in () if args.sweeps_only else SCENARIOS:
        base = load_scenario(ROOT / "configs" / "scenarios" / f"{name}.yaml")
        drag = base.sensor.velocity_drag
        half = with_push(base, scale=0.5)
        cases = [("paper", base, None), ("improved", base, improved),
                 ("improved + drag", base, dataclasses.replace(improved, residual_drag=drag)),
                 ("paper, ½ push", half, None), ("improved, ½ push", half, improved),
                 ("improved + drag, ½ push", half, dataclasses.replace(improved, residual_drag=drag)),
                 ("paper, ½ push, no drag", with_push(half, drag=0.0), None),
                 ("improved, ½ push, no drag", with_push(half, drag=0.0), improved)]
        for mode, sc, st in cases:
            log, pose0, reason = run(sc, params, virtual, st, rate, 14.0)
            m = evaluate(log, virtual, params, rate, pose0)
            rows.append((name, mode, m))
            print(f"| {name} | {mode} | {fmt(m['momentum_error_pct'], '.2f')} | {fmt(m['velocity_rms_mm_s'], '.1f')} | "
                  f"{fmt(m['rotation_rms_deg'], '.3f')} | {fmt(m['robot_rotation_rms_deg'], '.3f')} | "
                  f"{fmt(m['coast_correlation'], '.5f')} | {fmt(m['coast_v0_mm_s'], '.1f')} | "
                  f"{fmt(m['coast_s'], '.1f')} |", flush=True)

    if args.seeds > 0 and not args.sweeps_only:
        noise_floor_table(params, virtual, improved, rate, args.seeds)

    print("\n# Sweeps (push_x; improved settings; region verdict from the closed-loop check with its 30 % margin)\n")
    base = with_push(load_scenario(ROOT / "configs" / "scenarios" / "push_x.yaml"), drag=0.0)
    p_rate = params.at_rate(rate) if abs(params.rate_hz - rate) > 1e-6 else params
    r_edge = min_stable_ratio(p_rate, virtual, improved)
    print(f"Region edge (virtual/physical ratio, gain {improved.gain:g}): r ≥ {r_edge:.3f}\n")
    print("| sweep | value | in region | momentum err (%) | rotation RMS (°) | target rotation (°) | peak speed (mm/s) "
          "| behaviour | behaviour, mass over-estimated 25 % |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    strengths = (0.25, 0.5, 1.0, 1.25) if args.quick else (0.25, 0.5, 0.75, 1.0, 1.25)
    # {T} points (the home pose turns {T}'s y onto the world x of the push: x and z offsets make a lever).
    points = ([0.1228, -0.0145, -0.0142], [0.2028, -0.0145, -0.0142], [0.1228, -0.0145, 0.1]) if args.quick else \
        ([0.1228, -0.0145, -0.0142], [0.1728, -0.0145, -0.0142], [0.2228, -0.0145, -0.0142],
         [0.1228, -0.0145, 0.1], [0.0, 0.0, 0.0], [0.2228, -0.0145, 0.1])
    ratios = (0.05, 0.15, 0.3, 1.0, 3.0) if args.quick else (0.03, 0.05, 0.08, 0.12, 0.17, 0.2, 0.25, 0.3, 0.5, 1.0, 2.0, 4.0)
    sweep_rows = []

    def sweep_row(kind: str, value: str, sc: Scenario, virt: InertialParams, scale_r: float,
                  margin_run: bool = False, prm: ControllerParams = params) -> None:
        p_here = prm.at_rate(rate) if abs(prm.rate_hz - rate) > 1e-6 else prm
        inside = stability_report(p_here, virt, sc.payload, improved).stable
        log, pose0, reason = run(sc, prm, virt, improved, rate, 6.0, check=False)
        m = evaluate(log, virt, prm, rate, pose0, coasts=False)
        bad, why = diverged(log, reason, prm.max_speed)
        over = "–"
        bad2 = False
        if margin_run:
            log2, _, reason2 = run(sc, prm, virt, improved, rate, 6.0, check=False, estimate_scale=1.25)
            bad2, why2 = diverged(log2, reason2, prm.max_speed)
            over = "DIVERGED: " + why2 if bad2 else "settles" + (f" ({why2})" if why2 else "")
        sweep_rows.append((kind, scale_r, inside, bad or bad2, m))
        note = " (below the deadband: no contact)" if m["peak_speed_mm_s"] == 0.0 else ""
        print(f"| {kind} | {value}{note} | {'yes' if inside else 'NO'} | {fmt(m['momentum_error_pct'], '.2f')} | "
              f"{fmt(m['rotation_rms_deg'], '.3f')} | {fmt(m['target_rotation_deg'], '.2f')} | "
              f"{fmt(m['peak_speed_mm_s'], '.0f')} | {'DIVERGED: ' + why if bad else 'settles' + (f' ({why})' if why else '')} | "
              f"{over} |", flush=True)

    for s in strengths:
        sweep_row("strength", f"×{s:g} ({abs(base.pushes[0].force[0]) * s:.1f} N)", with_push(base, scale=s), virtual, 1.0)
    for pt in points:
        sweep_row("point", f"{np.round(np.asarray(pt) * 1e3).astype(int).tolist()} mm", with_push(base, scale=0.5, point=pt),
                  virtual, 1.0)
    # Mass ratio: the physical mock-up fixed (the scenario's), the virtual body r times as heavy, a short push (4 N for
    # 0.12 s, well above the 2.5 N deadband) and the speed cap raised to 1 m/s so a light body is not held at 200 mm/s
    # (the cap would hide an unstable loop: no acceleration at the cap).
    fast = dataclasses.replace(params, max_speed=1.0, max_angular_speed=3.0)
    for r in ratios:
        virt = InertialParams(virtual.mass * r, virtual.com, virtual.inertia * r)
        sweep_row("ratio", f"{r:g}", with_push(base, scale=0.5, duration_s=0.12), virt, r, margin_run=True,
                  prm=fast)
    print(f"\n({time.perf_counter() - t_start:.0f} s)")
    if args.plot:
        plot(sweep_rows, r_edge, args.plot)
        print(f"figure: {args.plot}")
    return 0


def noise_floor_table(params: ControllerParams, virtual: InertialParams, improved: CompensationSettings, rate: float,
                      seeds: int) -> None:
    """The improved mode's momentum error on the ½ pushes without drag: systematic (sensor without noise, drift or
    spikes) and over ``seeds`` noise realisations, against what white noise alone puts into the body.

    Noise floor: the body integrates the reading while the contact lasts, ``T_c`` (the section's ``contact_s``), so
    white noise of σ per sample adds an impulse error of σ·√(T_c·dt) along the push (the deadband, 2.5 N, zeroes the
    other two axes' noise); its magnitude has mean √(2/π)·σ·√(T_c·dt). No controller removes it: it is the
    operator's wrench as the sensor measured it. At 500 Hz the same σ per sample gives half the floor."""
    p = params.at_rate(rate) if abs(params.rate_hz - rate) > 1e-6 else params
    print(f"\n# Momentum error of the improved mode: systematic part and sensor-noise floor ({seeds} seeds, "
          f"{rate:g} Hz, ½ pushes, no drag)\n")
    print("| scenario | noise-free (%) | mean over seeds (%) | max (%) | seeds > 2 % | predicted noise mean (%) "
          "| contact T_c (s) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name in SCENARIOS:
        sc = with_push(with_push(load_scenario(ROOT / "configs" / "scenarios" / f"{name}.yaml"), scale=0.5), drag=0.0)
        quiet = dataclasses.replace(sc, sensor=dataclasses.replace(
            sc.sensor, force_noise_std=0.0, torque_noise_std=0.0, drift_std=(0.0, 0.0), spike_rate_hz=0.0))
        log, _, _ = run(quiet, params, virtual, improved, rate, 4.0)
        clean = push_phase_section(log, virtual, p)["pushes"][0]
        errs, contact = [], []
        for seed in range(1, seeds + 1):
            log, _, _ = run(dataclasses.replace(sc, seed=seed), params, virtual, improved, rate, 4.0)
            push = push_phase_section(log, virtual, p)["pushes"][0]
            errs.append(push["momentum_error_pct"])
            contact.append(push["contact_s"])
        e = np.asarray(errs, dtype=float)
        j = float(np.linalg.norm(clean["impulse_n_s"]))
        t_c = float(np.median(contact))
        predicted = 100.0 * math.sqrt(2.0 / math.pi) * sc.sensor.force_noise_std * math.sqrt(t_c / rate) / j
        print(f"| {name} | {clean['momentum_error_pct']:.3f} | {e.mean():.2f} | {e.max():.2f} | "
              f"{int((e > 2.0).sum())}/{seeds} | {predicted:.2f} | {t_c:.3f} |", flush=True)


def estimate_table(rate: float, seeds: int, hardware: bool) -> None:
    """The estimate's goals (module docstring, 3.): per scenario the noise-free run and ``seeds`` noisy ones.

    Columns: the impulse difference as the 3-vector ``100‖Ĵ − J‖/‖J‖`` (the goal's measure: the impulse is a vector
    and the momentum error it is paired with is one) and along the push ``100|(Ĵ − J)·J|/‖J‖²``; the seeds within
    2 %; σ_J along the push and the Cramér–Rao floor ``σ_n dt √n_c`` of any unbiased estimate (n_c true contact rows,
    the bias taken as known, ``wrench_estimate.impulse_noise_floor``); the scatter of ``z = (Ĵ − J)/σ_J`` over the
    seeds (its standard deviation: 1 when σ_J is right; along the push and pooled over the three axes); coverage
    within 1.96σ along the push and of ``Σ z² ≤ 7.81`` (χ², 3 dof, 95 %); the rows summed against the true contact's.
    Scenario i runs seeds ``1000·i + 1 … 1000·i + N``."""
    from control.analysis.push_estimate import push_phase
    from control.analysis.wrench_estimate import EstimateInputs, impulse_noise_floor

    cfg = load_mockup()
    print(f"\n# Push phase against the estimated external wrench vs the ground truth ({seeds} seeds, {rate:g} Hz, "
          "paper mode)\n")
    print("| scenario | sensor | impulse diff. ‖·‖ mean / max (%) | within 2 % | along the push mean / max (%) | "
          "σ_J (% of J) | noise floor (% of J) | z scatter along / all axes | within 1.96σ | χ²₃ ≤ 7.81 | "
          "momentum-error diff. mean / max (pp) | rotation-RMS diff. mean / max (°) | rows summed / contact | "
          "missed pushes |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    names = [(n, f"configs/scenarios/{n}.yaml") for n in SCENARIOS]
    if hardware:
        names += [(f"paper_hardware_{n}", f"configs/scenarios/paper_hardware_{n}.yaml") for n in SCENARIOS]
    for index, (name, rel) in enumerate(names):
        if not (ROOT / rel).is_file():
            continue
        base = load_scenario(ROOT / rel)
        # The known residual drag added back (ident fit --coast identifies it: docs/how-it-works/push-phase.md).
        params = dataclasses.replace(cfg.controller, push_phase=dataclasses.replace(
            cfg.controller.push_phase, residual_drag=base.sensor.velocity_drag))
        p = params.at_rate(rate) if abs(params.rate_hz - rate) > 1e-6 else params
        quiet = dataclasses.replace(base, sensor=dataclasses.replace(
            base.sensor, force_noise_std=0.0, torque_noise_std=0.0, drift_std=(0.0, 0.0), spike_rate_hz=0.0))
        runs = [("noise-free", quiet, [None])] if not name.startswith("paper_hardware") else []
        # Seeds of their own per scenario: one seed draws the same sensor noise in every scenario (the pushes start
        # at the same row), so shared seeds made the three rows one sample of the noise, not three.
        runs.append(("as shipped", base, list(range(1000 * index + 1, 1000 * index + seeds + 1))))
        for label, sc, seed_list in runs:
            imp, axis, sig, floor, z_axis, z_all, cover, chi, mom, rot, rows = ([] for _ in range(11))
            missed = 0
            for seed in seed_list:
                run_sc = sc if seed is None else dataclasses.replace(sc, seed=seed)
                log, _, _ = run(run_sc, params, cfg.payload, None, rate, 9.0)
                sec = push_phase(log, cfg.payload, p, EstimateInputs(cfg.payload))
                push = sec["pushes"][0] if sec.get("pushes") else None
                if push is None or push.get("estimated") is None:
                    missed += 1
                    continue
                est, d = push["estimated"], push["difference"]
                jt = np.asarray(push["impulse_n_s"], dtype=float)
                je = np.asarray(est["impulse_n_s"], dtype=float)
                sj = np.asarray(est["impulse_std_n_s"], dtype=float)
                jn = float(np.linalg.norm(jt))
                k = int(np.argmax(np.abs(jt)))
                imp.append(d["impulse_pct"])
                axis.append(abs(d["impulse_axis_pct"]))
                sig.append(100.0 * sj[k] / jn)
                n_c = int(round(push["contact_s"] / p.dt))
                floor.append(100.0 * impulse_noise_floor(sc.sensor.force_noise_std, p.dt, n_c, 10**9) / jn)
                rows.append((int(round(est["contact_s"] / p.dt)), n_c))
                if np.all(sj > 0):
                    z = (je - jt) / sj
                    z_axis.append(z[k])
                    z_all.extend(z.tolist())
                    cover.append(abs(z[k]) <= 1.96)
                    chi.append(float(np.sum(z**2)) <= 7.81)
                mom.append(abs(d["momentum_error_pp"]))
                rot.append(abs(d["rotation_rms_deg"]))

            def mm(v: list[float], spec: str) -> str:
                return "–" if not v else f"{np.mean(v):{spec}} / {np.max(v):{spec}}"

            def sd(v: list[float]) -> str:
                return "–" if len(v) < 2 else f"{np.std(v, ddof=1):.2f}"

            within = f"{sum(x <= 2.0 for x in imp)}/{len(imp)}"
            summed = "–" if not rows else f"{np.mean([r[0] for r in rows]):.1f} / {np.mean([r[1] for r in rows]):.1f}"
            print(f"| {name} | {label} | {mm(imp, '.2f')} | {within} | {mm(axis, '.2f')} | "
                  f"{fmt(float(np.mean(sig)) if sig else None, '.2f')} | "
                  f"{fmt(float(np.mean(floor)) if floor else None, '.2f')} | {sd(z_axis)} / {sd(z_all)} | "
                  f"{sum(cover)}/{len(imp)} | {sum(chi)}/{len(imp)} | {mm(mom, '.2f')} | {mm(rot, '.3f')} | "
                  f"{summed} | {missed} |", flush=True)


def plot(sweep_rows: list[Any], r_edge: float, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    rr = [(r, m["momentum_error_pct"], bad) for kind, r, _, bad, m in sweep_rows if kind == "ratio"]
    for r, e, bad in rr:
        ax[0].semilogx(r, e if e is not None and e < 100 else 100, "x" if bad else "o", color="C3" if bad else "C0")
    ax[0].axvline(r_edge, color="k", ls="--", label=f"region edge r = {r_edge:.3f} (30 % margin)")
    ax[0].set_xlabel("virtual / physical mass ratio")
    ax[0].set_ylabel("momentum error (%), capped at 100")
    ax[0].set_title("Mass-ratio sweep: o settles, x diverges (nominal or 25 % over-estimate)")
    ax[0].legend()
    ss = [(m["peak_speed_mm_s"], m["momentum_error_pct"], m["rotation_rms_deg"]) for kind, _, _, _, m in sweep_rows
          if kind in ("strength", "point")]
    ax[1].plot([s[0] for s in ss], [s[1] for s in ss], "o", label="momentum error (%)")
    ax[1].plot([s[0] for s in ss], [s[2] for s in ss], "s", label="rotation RMS (°)")
    ax[1].axhline(2.0, color="C0", ls=":")
    ax[1].axhline(0.5, color="C1", ls=":")
    ax[1].set_xlabel("peak speed of the emulated body (mm/s)")
    ax[1].set_title("Strength and push-point sweeps (improved mode)")
    ax[1].legend()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    raise SystemExit(main())
