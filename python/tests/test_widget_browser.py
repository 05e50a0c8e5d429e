"""illume.widgets.explore in a real browser: notebooks/10-explore.ipynb served
by Voilà on 127.0.0.1, driven in Debian's Chromium by Playwright. A slider is
moved with the keyboard and the image must become the render of the changed
scene; a click must explain the clicked pixel, with rgb8 the image's pixel."""

from __future__ import annotations

import io
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np
import pytest

import illume
from conftest import REPO

CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
# As root on a closed network: no sandbox, and nothing that calls out.
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
NOTEBOOK = REPO / "notebooks" / "10-explore.ipynb"
WIDTH, HEIGHT = 480, 270  # what the notebook asks for
LOAD_MS = 120_000  # Voilà starts a kernel per page and runs the notebook
STEP_MS = 30_000

sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is in python/requirements-test.txt")
pytest.importorskip("voila", reason="voila is in python/requirements-test.txt")
if not os.path.exists(CHROMIUM):
    pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium; .ci/run installs it)", allow_module_level=True)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def voila_url():
    port = _free_port()
    tmp = Path(tempfile.mkdtemp(prefix="illume-voila-"))
    env = dict(os.environ)
    # No user configuration (a token, a password) leaks in.
    env.update(JUPYTER_CONFIG_DIR=str(tmp / "config"), JUPYTER_RUNTIME_DIR=str(tmp / "runtime"), JUPYTER_PLATFORM_DIRS="1", PYTHONUNBUFFERED="1")
    voila = shutil.which("voila", path=str(Path(sys.executable).parent)) or "voila"
    log = open(tmp / "voila.log", "w+")
    proc = subprocess.Popen(
        [voila, str(NOTEBOOK), "--no-browser", f"--port={port}", "--Voila.ip=127.0.0.1", "--Voila.port_retries=0", "--Voila.auto_token=False"],
        cwd=NOTEBOOK.parent,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 90
        while True:
            if proc.poll() is not None:
                log.seek(0)
                raise RuntimeError(f"voila exited with {proc.returncode}:\n{log.read()}")
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                    break
            except OSError:
                if time.monotonic() > deadline:
                    raise TimeoutError("voila did not listen within 90 s")
                time.sleep(0.2)
        yield f"http://127.0.0.1:{port}/"
    finally:
        # SIGTERM lets Voilà shut its kernels down; then the whole group goes.
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                pass
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait(timeout=5)
        log.close()
        shutil.rmtree(tmp, ignore_errors=True)


# The PNG the page shows, decoded by the browser: one pixel's RGB.
PIXEL_JS = """([img, x, y]) => {
  const c = document.createElement('canvas');
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext('2d'); g.drawImage(img, 0, 0);
  return Array.from(g.getImageData(x, y, 1, 1).data.slice(0, 3));
}"""


def test_explore_follows_a_slider_and_explains_a_click(voila_url, tmp_path):
    scene = illume.Scene.default()
    gold_ks = scene.materials["gold"].ks
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            context = browser.new_context(viewport={"width": 1000, "height": 800}, device_scale_factor=1)
            # The closed network: only this machine (Voilà's page asks a CDN for a font).
            context.route(
                "**/*",
                lambda r: r.continue_() if urlsplit(r.request.url).hostname in ("127.0.0.1", "localhost") or not r.request.url.startswith("http") else r.abort(),
            )
            page = context.new_page()
            errors: list = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(voila_url, timeout=LOAD_MS)
            img = page.locator("img.widget-image")
            img.wait_for(timeout=LOAD_MS)
            handle = page.locator(".illume-materials-gold-ks .noUi-handle")
            handle.wait_for(timeout=LOAD_MS)
            page.wait_for_function("el => el.complete && el.naturalWidth === %d" % WIDTH, arg=img.element_handle(), timeout=STEP_MS)
            before = img.get_attribute("src")

            # The slider: ten presses of ArrowRight, 0.01 each.
            handle.focus()
            for _ in range(10):
                page.keyboard.press("ArrowRight")
            page.wait_for_function("([el, old]) => el.src !== old", arg=[img.element_handle(), before], timeout=STEP_MS)
            # The preview comes first; then the full image once the slider rests.
            page.locator(".illume-status .illume-image").wait_for(timeout=STEP_MS)
            page.wait_for_function("el => el.complete && el.naturalWidth === %d" % WIDTH, arg=img.element_handle(), timeout=STEP_MS)
            shown_ks = float(handle.get_attribute("aria-valuenow"))
            assert abs(shown_ks - (gold_ks + 0.1)) < 1e-9, shown_ks

            scene.materials["gold"].ks = shown_ks
            expected = illume.render(scene, width=WIDTH, height=HEIGHT).to_uint8()
            unchanged = illume.render(illume.Scene.default(), width=WIDTH, height=HEIGHT).to_uint8()
            changed = np.argwhere(np.any(expected != unchanged, axis=2))
            assert len(changed), "a brighter highlight on the gold changes pixels"
            # Where the gold's highlight changed, and at a corner: the page's pixel is the render's.
            # (Full images of values on the way may show first: wait for the last.)
            for y, x in [tuple(changed[len(changed) // 2]), (5, 5)]:
                want = expected[y, x].tolist()
                try:
                    page.wait_for_function(
                        "([img, x, y, want]) => img.complete && img.naturalWidth === %d && (%s)([img, x, y]).every((v, i) => v === want[i])" % (WIDTH, PIXEL_JS),
                        arg=[img.element_handle(), int(x), int(y), want],
                        timeout=STEP_MS,
                    )
                except sync_api.TimeoutError:
                    got = page.evaluate(PIXEL_JS, [img.element_handle(), int(x), int(y)])
                    raise AssertionError(f"pixel ({x}, {y}) shows {got}, the render has {want}")

            # A click explains that pixel: its rgb8 is the image's pixel.
            y, x = (int(v) for v in changed[len(changed) // 3])
            img.click(position={"x": x + 0.5, "y": y + 0.5})
            page.locator(".illume-explain .illume-pixel", has_text=f"pixel ({x}, {y})").wait_for(timeout=STEP_MS)
            rgb8 = page.locator(".illume-explain .illume-rgb8").inner_text()
            assert rgb8 == "(" + ", ".join(str(v) for v in expected[y, x]) + ")", rgb8
            assert "f_att" in page.locator(".illume-explain").inner_text()
            shot = Path(os.environ.get("ILLUME_SCREENSHOT_DIR", tmp_path)) / "explore.png"
            page.screenshot(path=str(shot), full_page=True)
            assert not errors, errors
        finally:
            browser.close()
