"""The 3D view in a real browser (headless Chromium): ``control run --view`` and ``control view LOG``.

What is checked against what was not computed by the view: the speed panel against the push the scenario makes
(at rest 0, then a coast above 50 mm/s: the scenario's shove gives ≈ 110 mm/s, docs/how-it-works/controller.md); the objects
by their colours in the rendered screenshot; the replayed mock-up against the log's flange pose and the config's
CoM, composed here with scipy's rotation (not pinocchio), and its image position against the browser's own camera.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from control.logs import meta_path

from browser import browser_page, field, free_port, hue_mask, hue_of, recorded, screenshot

pytestmark = pytest.mark.slow

MIN_PIXELS = 80
"""Pixels of an object's hue that count as 'drawn' in an 800×560 screenshot."""
MIN_STD = 12.0
"""Pixel standard deviation (0–255) above which a screenshot is not blank (a uniform page is ~0–3)."""


def _objects_drawn(img: np.ndarray) -> dict[str, int]:
    from control.view.server import MOCKUP_COLOUR, ROBOT_COLOUR, WORKSPACE_COLOUR

    return {name: int(hue_mask(img, hue_of(c)).sum())
            for name, c in (("robot", ROBOT_COLOUR), ("mockup", MOCKUP_COLOUR), ("workspace", WORKSPACE_COLOUR))}


def _project(camera, point: np.ndarray, width: int, height: int) -> np.ndarray:
    """Pixel of a world point through the browser's camera (viser reports it in OpenCV axes: +z looks, +y down)."""
    w, x, y, z = camera.wxyz
    r_wc = Rotation.from_quat([x, y, z, w]).as_matrix()
    pc = r_wc.T @ (np.asarray(point) - np.asarray(camera.position))
    f = 0.5 * height / np.tan(0.5 * camera.fov)
    return np.array([0.5 * width + f * pc[0] / pc[2], 0.5 * height + f * pc[1] / pc[2]])


def test_control_run_view_draws_the_scene_and_its_speed_panel_follows_the_push(tmp_path: Path) -> None:
    # The real command line a user types, defaults included: the view waits for the browser before anything moves.
    from configs import SCENARIO_DIR

    port = free_port()
    log = tmp_path / "run.csv"
    proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; from control.cli import main; sys.exit(main())", "run", "--view",
         "--view-port", str(port), "--view-wait", "150", "--view-linger", "60", "--quiet",
         "--scenario", str(SCENARIO_DIR / "push_x.yaml"), "--duration", "10", "--log", str(log)],
        cwd=tmp_path, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        with browser_page(f"http://127.0.0.1:{port}") as page:
            field(page, "stop").wait_for()
            # Headless Chromium renders WebGL in software: redrawing the moving scene takes both cores and the page's
            # own scripts (the panels, the recorder) then run only after the run. The canvas is hidden while the
            # run goes and shown again for the screenshot; a browser with a GPU draws both at once.
            hidden = page.add_style_tag(content="canvas { display: none !important; }")
            deadline = time.monotonic() + 150.0
            while field(page, "stop").input_value() == "running" and proc.poll() is None:
                assert time.monotonic() < deadline, "the run never ended"
                time.sleep(0.2)
            assert field(page, "stop").input_value() != "running", proc.communicate()
            speeds = [float(v) for v in recorded(page, "speed (mm/s)")]
            hidden.evaluate("e => e.remove()")
            time.sleep(3.0)
            img = screenshot(page, "control-run")
    finally:
        proc.send_signal(signal.SIGINT)  # ends the 60 s linger
        _, err = proc.communicate(timeout=60)
    assert "Traceback" not in err, err
    # At rest before the shove (the bias calibration holds the body still), then the coast it gives (≈ 110 mm/s).
    assert speeds[0] < 1.0 and max(speeds) > 50.0, speeds
    drawn = _objects_drawn(img)
    assert min(drawn.values()) >= MIN_PIXELS, drawn
    assert float(img.std()) > MIN_STD
    meta = yaml.safe_load(meta_path(log).read_text(encoding="utf-8"))
    assert meta["exit_code"] == 0 and meta["samples"] > 1000  # the run itself went its 10 s at 125 Hz


def test_control_view_replay_slider_puts_mockup_at_logged_pose(sim_run_log: Path) -> None:
    from control.analysis.report import load, run_validation
    from control.view.player import ReplayPlayer
    from control.view.replay import build_track
    from control.view.server import ViewServer
    from control.logs import read_log

    loaded = load(sim_run_log)
    track = build_track(loaded.log, run_validation(sim_run_log)[1])
    assert any(iv.kind == "coast" for iv in track.intervals) and track.predictions
    port = free_port()
    view = ViewServer(loaded.payload, [-1.05, -0.75, 0.2], [-0.1, 0.45, 1.05], port=port)
    player = ReplayPlayer(view, track, "test")
    try:
        with browser_page(view.url) as page:
            page.locator("[role=slider]").first.wait_for()
            assert view.wait_for_browser(150.0)
            bar = page.locator(".mantine-Slider-root").first.bounding_box()
            page.mouse.click(bar["x"] + 0.6 * bar["width"], bar["y"] + 0.5 * bar["height"])
            time.sleep(1.5)
            t_shown = float(page.locator("[role=slider]").first.get_attribute("aria-valuenow"))
            assert 0.4 * track.duration_s < t_shown < 0.8 * track.duration_s, t_shown
            img = screenshot(page, "control-view")
            client = next(iter(view.server.get_clients().values()))
            cam = client.camera
    finally:
        player.close()
        view.stop()
    # The log's pose at that time, composed independently: p + R(rotvec) c.
    raw = read_log(sim_run_log)
    t = raw.time - raw.time[0]
    k = int(np.searchsorted(t, t_shown, side="right") - 1)
    pose = raw.vector("actual_TCP_pose", 6)[k]
    expected = pose[:3] + Rotation.from_rotvec(pose[3:]).as_matrix() @ loaded.payload.com
    np.testing.assert_allclose(view.mockup_centre(), expected, atol=1e-6)
    # ... and the browser drew it there: the green pixels' centre near the projected CoM.
    green = hue_mask(img, hue_of((40, 190, 90)))
    assert green.sum() >= MIN_PIXELS
    ys, xs = np.nonzero(green)
    h, w = green.shape
    uv = _project(cam, expected, w, h)
    centroid = np.array([xs.mean(), ys.mean()])
    assert np.linalg.norm(centroid - uv) < 0.08 * h, (centroid, uv)
    assert float(img.std()) > MIN_STD


@pytest.fixture(scope="module")
def sim_run_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A `control run` log on the simulator: scenario push_x (one shove at 6 s), 8 s after the calibration."""
    from configs import SCENARIO_DIR
    from control.robot.sim.backend import SimRobot
    from control.config import load_mockup, load_robot_limits, load_scenario
    from control.runner import RunOptions, run_session

    path = tmp_path_factory.mktemp("view") / "run.csv"
    result = run_session(SimRobot(load_scenario(SCENARIO_DIR / "push_x.yaml"), rate_hz=125.0),
                         RunOptions(load_mockup(), load_robot_limits(), 125.0, 8.0, path, status=False))
    assert result.exit_code == 0, result.reason
    return path
