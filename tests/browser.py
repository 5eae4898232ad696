"""Headless Chromium for the view's browser tests: Debian's ``/usr/bin/chromium`` driven by playwright (no
``playwright install``: the network is closed), and the screenshot measures the tests use.

Both are hard test dependencies (``.ci/run`` installs them): a missing one fails the tests, it does not skip them.
"""

from __future__ import annotations

import colorsys
import contextlib
import io
import shutil
import socket
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any, Iterator

import numpy as np

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 800, "height": 560}
SCREENSHOT_DIR = Path(tempfile.gettempdir()) / "ur-floating-view-screenshots"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


RECORDER = """
window.__fields = {};
setInterval(() => {
  for (const label of document.querySelectorAll('label')) {
    const row = label.closest('.mantine-Flex-root');
    const input = row && row.querySelector('input');
    if (!input) continue;
    const name = label.textContent.trim();
    const seen = window.__fields[name] || (window.__fields[name] = []);
    if (seen.length === 0 || seen[seen.length - 1] !== input.value) seen.push(input.value);
  }
}, 15);
"""
"""Installed before the page's own scripts: every 15 ms, each GUI field's value when it changed, in the browser itself
(a poll from the test through playwright takes longer than the loop's fastest changes on a loaded machine)."""


def recorded(page: Any, label: str) -> list[str]:
    """The successive values the browser showed in the field ``label`` (see :data:`RECORDER`)."""
    return list(page.evaluate(f"() => window.__fields[{label!r}] || []"))


@contextlib.contextmanager
def browser_page(url: str, timeout_s: float = 150.0) -> Iterator[Any]:
    """A page of a fresh Chromium profile on ``url``, once the server answers."""
    from playwright.sync_api import sync_playwright

    assert Path(CHROMIUM).exists(), f"{CHROMIUM} missing: apt-get install -y chromium (see .ci/run)"
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            urllib.request.urlopen(url, timeout=5.0).close()
            break
        except OSError:
            assert time.monotonic() < deadline, f"nothing listens on {url}"
            time.sleep(0.1)
    profile = tempfile.mkdtemp(prefix="ur-floating-chromium-")
    try:
        with sync_playwright() as p:
            ctx = p.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, headless=True, args=FLAGS,
                                                       viewport=VIEWPORT)
            try:
                page = ctx.new_page()
                page.set_default_timeout(timeout_s * 1000)
                page.add_init_script(RECORDER)
                page.goto(url)
                yield page
            finally:
                ctx.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)


def field(page: Any, label: str) -> Any:
    """The input beside a viser GUI label (viser draws the label as text, not a ``<label for>``)."""
    return page.locator(f"xpath=//label[normalize-space(.)='{label}']/following::input[1]")


def screenshot(page: Any, name: str) -> np.ndarray:
    """(H, W, 3) uint8 RGB of the page, also saved under :data:`SCREENSHOT_DIR` for a person to look at."""
    import matplotlib.image as mpimg

    SCREENSHOT_DIR.mkdir(parents=True, exist_ok=True)
    png = page.screenshot()
    (SCREENSHOT_DIR / f"{name}.png").write_bytes(png)
    img = mpimg.imread(io.BytesIO(png), format="png")
    return (np.asarray(img)[..., :3] * 255).astype(np.uint8) if img.dtype != np.uint8 else img[..., :3]


def hue_mask(img: np.ndarray, hue_deg: float, tolerance_deg: float = 12.0, min_saturation: float = 0.35,
             min_value: float = 0.25) -> np.ndarray:
    """Pixels of a hue (lit surfaces keep their hue, not their brightness), saturated enough not to be grey."""
    rgb = img.reshape(-1, 3).astype(float) / 255.0
    hsv = _hsv(rgb)
    dh = np.abs((hsv[:, 0] * 360.0 - hue_deg + 180.0) % 360.0 - 180.0)
    ok = (dh <= tolerance_deg) & (hsv[:, 1] >= min_saturation) & (hsv[:, 2] >= min_value)
    return ok.reshape(img.shape[:2])


def _hsv(rgb: np.ndarray) -> np.ndarray:
    """Vectorised RGB → HSV (all in [0, 1])."""
    mx, mn = rgb.max(axis=1), rgb.min(axis=1)
    d = mx - mn
    h = np.zeros(len(rgb))
    safe = d > 1e-12
    r, g, b = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    rm = safe & (mx == r)
    gm = safe & (mx == g) & ~rm
    bm = safe & ~rm & ~gm
    h[rm] = ((g[rm] - b[rm]) / d[rm]) % 6.0
    h[gm] = (b[gm] - r[gm]) / d[gm] + 2.0
    h[bm] = (r[bm] - g[bm]) / d[bm] + 4.0
    s = np.where(mx > 1e-12, d / np.maximum(mx, 1e-12), 0.0)
    return np.column_stack([h / 6.0, s, mx])


def hue_of(rgb: tuple[int, int, int]) -> float:
    """Hue of an RGB colour (degrees)."""
    return colorsys.rgb_to_hsv(*(c / 255.0 for c in rgb))[0] * 360.0
