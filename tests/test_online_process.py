"""The online identification in a process of its own (paced loops): the same estimates as the in-loop
path on the same records, and faults of that process (killed, the run interrupted) never stop the run or cost it
a logged sample."""

from __future__ import annotations

import dataclasses
import os
import signal
from pathlib import Path

import numpy as np
import pytest

import control.online.identification as online_id
from control.config import CONFIG_DIR, load_mockup, load_robot_limits, load_scenario
from control.logs import read_log
from control.online.estimation import RECORD_WIDTH, EstimationCore, fill_record
from control.online.process import EstimatorProcess
from control.robot.sim.backend import SimRobot
from control.runner import RunOptions, StopRequest, run_session
from control.payload import PAPER_NOISE_STD

RATE = 125.0
SCENARIOS = CONFIG_DIR / "scenarios"


def _samples(tmp_path: Path) -> list[tuple]:  # type: ignore[type-arg]
    """The samples (:func:`fill_record`'s arguments) ``control run`` would give the estimator on grasp_x (a push, a
    coast, a 2 kg part at 9 s): from an unpaced run's log (online identification off: the paper's loop)."""
    opts = RunOptions(load_mockup(), load_robot_limits(), RATE, 12.0, tmp_path / "grasp.csv", status=False)
    run_session(SimRobot(load_scenario(SCENARIOS / "grasp_x.yaml"), rate_hz=RATE), opts)
    c = read_log(tmp_path / "grasp.csv").columns

    def vec(name: str, n: int) -> np.ndarray:
        return np.stack([c[f"{name}_{i}"] for i in range(n)], axis=1)

    pose, speed, raw = vec("actual_TCP_pose", 6), vec("actual_TCP_speed", 6), vec("ft_raw_wrench", 6)
    contact = (c["force_counter"] > 0) | (c["spike_rejected"] > 0)
    return [(c["timestamp"][k], pose[k], speed[k], raw[k], bool(contact[k]))
            for k in range(len(contact))]


def test_the_process_gives_the_in_loop_estimates_bit_for_bit(tmp_path: Path) -> None:
    samples = _samples(tmp_path)
    payload = load_mockup().payload
    rest_pose, rest_raw = samples[0][1], samples[0][3]
    core = EstimationCore(payload, RATE, rest_pose, rest_raw, PAPER_NOISE_STD, 8.0)
    in_loop: dict[int, np.ndarray] = {}
    for sample in samples:
        rec = np.empty(RECORD_WIDTH)
        fill_record(rec, *sample)
        if core.add(rec):
            assert core.view is not None
            in_loop[core.view.records] = core.view.pack()
    assert core.view is not None and core.view.changes >= 1  # the part was detected: the data exercise every branch
    proc = EstimatorProcess(payload, RATE, rest_pose, rest_raw, PAPER_NOISE_STD, 8.0)
    polled = []
    for sample in samples:
        proc.put(*sample)
        got = proc.poll()
        if got is not None:
            polled.append(np.array(got))
    info = proc.close(samples[-1][0])
    assert info["estimator"] == "ran to the end in its own process"
    assert info["records_sent"] == info["records_taken"] == len(samples) and info["records_lost"] == 0
    assert proc.latest is not None
    np.testing.assert_array_equal(np.array(proc.latest), in_loop[max(in_loop)])
    for p in polled:  # every estimate the loop saw mid-stream is the in-loop one after the same records
        np.testing.assert_array_equal(p, in_loop[int(p[-1])])


class _Recorded(EstimatorProcess):
    made: list[EstimatorProcess] = []

    def __init__(self, *args, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__(*args, **kwargs)
        _Recorded.made.append(self)


def _paced_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, on_step,  # type: ignore[no-untyped-def]
               stop: StopRequest | None = None):
    _Recorded.made = []
    monkeypatch.setattr(online_id, "EstimatorProcess", _Recorded)
    cfg = load_mockup()
    cfg = dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller, online_identification=True))
    opts = RunOptions(cfg, load_robot_limits(), RATE, 4.0, tmp_path / "run.csv", status=False)
    robot = SimRobot(load_scenario(SCENARIOS / "push_x.yaml"), rate_hz=RATE, realtime=True)
    result = run_session(robot, opts, stop=stop, on_step=on_step)
    assert len(_Recorded.made) == 1
    return result, read_log(tmp_path / "run.csv"), _Recorded.made[0]


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_a_killed_estimator_process_leaves_the_run_finishing_with_its_log(tmp_path: Path,
                                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    kill_at = 250  # 2 s into the 4 s run
    schedulers: list[int] = []

    def on_step(k: int, st, r) -> None:  # type: ignore[no-untyped-def]
        if k == kill_at:
            pid = _Recorded.made[0].pid
            # started from the loop at real-time priority, it runs at normal priority (it must never stall the loop)
            schedulers.append(os.sched_getscheduler(pid))
            os.kill(pid, signal.SIGKILL)

    result, log, proc = _paced_run(tmp_path, monkeypatch, on_step)
    assert result.exit_code == 0 and result.code == "duration", result.reason
    cols = log.columns
    # Every period logged; on a loaded machine a late period is caught up (model_periods > 1), so the periods the
    # rows stand for, not the rows, add up to the duration.
    assert len(cols["timestamp"]) == result.steps and cols["model_periods"].sum() >= int(4.0 * RATE) - 1
    said = log.meta["online_identification"]["estimator"]
    assert "ended" in said and "-9" in said, said
    # After the kill (detected within CHECK_EVERY_S) the columns hold the last estimate: no new one arrives.
    after = int(kill_at + online_id.CHECK_EVERY_S * RATE + 1)
    assert np.isfinite(cols["online_mass"][after]) and np.all(cols["online_mass"][after:] == cols["online_mass"][after])
    assert _gone(proc.pid) and schedulers == [os.SCHED_OTHER]


def test_a_stop_request_ends_the_run_and_its_estimator_process(tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    stop = StopRequest()

    def on_step(k: int, st, r) -> None:  # type: ignore[no-untyped-def]
        if k == 200:
            stop.request("interrupted", "interrupted (Ctrl-C)")

    result, log, proc = _paced_run(tmp_path, monkeypatch, on_step, stop)
    assert result.exit_code == 130 and len(log.columns["timestamp"]) == result.steps == 201
    info = log.meta["online_identification"]
    assert info["estimator"] == "ran to the end in its own process"
    assert info["records_taken"] == info["records_sent"] == result.steps and info["records_lost"] == 0
    assert _gone(proc.pid)
