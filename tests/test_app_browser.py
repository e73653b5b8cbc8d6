"""End to end: ``dmpmanifold app`` in a subprocess, the page in headless Chromium (Selenium).

The page draws over a websocket after the HTML loads, so every check waits for its element
(never a screenshot on load). A click on the floor is a real mouse click at the pixel where
Plotly draws the grid point (from the figure's own axes). Skipped only when Debian's
``chromium`` / ``chromedriver`` are absent (``.ci/run`` installs them under CI).

``DMPMANIFOLD_APP_SCREENSHOT=path.png`` saves a screenshot of the planned page there.
"""

from __future__ import annotations

import math
import os
import shutil
import socket
import subprocess
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from selenium import webdriver
from selenium.common.exceptions import TimeoutException
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import WebDriverWait

from dmpmanifold.app import planning as P

from conftest import dmpmanifold_command

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(CHROMIUM is None or CHROMEDRIVER is None,
                       reason="needs Debian's chromium and chromium-driver (apt-get install chromium chromium-driver)"),
]
WAIT_S = 120  # two shared cores: the first page (Plotly, WebGL in software) can take a while


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def app(fitted_throw_folder, tmp_path_factory):
    """The app serving the default kernel map of ``fit`` (125 throws), as a user starts it."""
    port = _free_port()
    log = tmp_path_factory.mktemp("app") / "server.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen(dmpmanifold_command() + ["app", "--model", str(fitted_throw_folder / "model"),
                                                        "--port", str(port)], stdout=out, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + WAIT_S
        while True:
            if proc.poll() is not None:
                pytest.fail(f"the app exited with {proc.returncode}: {log.read_text()[-2000:]}")
            try:
                with urllib.request.urlopen(f"{url}/_stcore/health", timeout=2) as r:
                    if r.status == 200:
                        break
            except OSError:
                pass
            if time.monotonic() > deadline:
                pytest.fail(f"the app did not answer within {WAIT_S} s: {log.read_text()[-2000:]}")
            time.sleep(0.3)
        yield url, P.load_model(fitted_throw_folder / "model")
    finally:  # the server goes whatever happened above
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=15)


@pytest.fixture(scope="module")
def browser():
    opts = webdriver.ChromeOptions()
    # 1280 x 1000: the wide layout keeps the floor and the answer side by side; SwiftShader draws
    # every frame of the page's WebGL in software, and at 1600 x 1800 (2.25 times the pixels) the
    # test took twice as long (measured: 144 s against 67-70 s on a loaded machine, the 3-D
    # scene's first frame most of it)
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1280,1000",
                # WebGL (Plotly's 3-D scene and the floor's grid) in software
                "--use-angle=swiftshader", "--enable-unsafe-swiftshader"):
        opts.add_argument(arg)
    opts.binary_location = CHROMIUM
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    try:
        yield driver
    finally:
        driver.quit()


def _wait(driver, css: str, text: str | None = None, timeout: float = WAIT_S):
    """The element matching ``css`` (containing ``text``) once the page has drawn it."""
    def found(d):
        for el in d.find_elements(By.CSS_SELECTOR, css):
            try:
                if text is None or text in el.text:
                    return el
            except Exception:  # noqa: BLE001 - redrawn under us: look again
                return False
        return False

    try:
        return WebDriverWait(driver, timeout, poll_frequency=0.25).until(found)
    except TimeoutException:
        body = driver.find_element(By.TAG_NAME, "body").text[-1500:]
        raise AssertionError(f"no {css!r}{f' with {text!r}' if text else ''} within {timeout} s; page: {body}") from None


_PIXEL_JS = """
const gd = document.querySelector('.st-key-floor .js-plotly-plot');
const fl = gd._fullLayout, rect = gd.getBoundingClientRect();
return [fl.xaxis._offset + fl.xaxis.l2p(arguments[0]), fl.yaxis._offset + fl.yaxis.l2p(arguments[1]),
        rect.width, rect.height];
"""


def _click_floor(driver, r_m: float, alpha_deg: float) -> None:
    """A mouse click on the floor's top view at the landing point (r, alpha)."""
    a = math.radians(alpha_deg)
    x, y = r_m * math.cos(a), r_m * math.sin(a)
    plot = _wait(driver, ".st-key-floor .js-plotly-plot")
    px, py, w, h = driver.execute_script(_PIXEL_JS, y, x)  # horizontal = world y, vertical = world x
    ActionChains(driver).move_to_element_with_offset(plot, px - w / 2, py - h / 2).click().perform()


def _grid_point(grid: P.SupportGrid, supported: bool, r_m: float, alpha_deg: float) -> tuple[float, float]:
    """The grid point of the given kind nearest to (r, alpha) on the floor."""
    a = math.radians(alpha_deg)
    idx = np.flatnonzero(grid.supported == supported)
    d = np.hypot(grid.x_m[idx] - r_m * math.cos(a), grid.y_m[idx] - r_m * math.sin(a))
    i = idx[int(np.argmin(d))]
    return float(grid.r_m[i]), float(grid.alpha_deg[i])


def _input_value(driver, label: str) -> str:
    el = _wait(driver, f'input[aria-label="{label}"]')
    return el.get_attribute("value")


def test_click_plans_the_target_shows_the_3d_throw_and_a_refusal_says_why(app, browser):
    url, model = app
    browser.get(url)
    # the opening target's plan and the 3-D view (a WebGL scene) are drawn
    _wait(browser, ".st-key-plan", "endpoint meta parameters")
    _wait(browser, ".st-key-throw3d .js-plotly-plot .gl-container canvas")

    # a click on a supported point plans it: the inputs take the point, the numbers are the adapter's
    h = {"h_m": model.default_target["h_m"]} if model.takes_height else {}
    grid = P.support_grid(model, h_m=h.get("h_m"))
    r, a = _grid_point(grid, True, model.default_target["r_m"] + 0.05, model.default_target["alpha_deg"] + 5)
    expected = P.plan_target(model, {**P.floor_target(r, a), **h})
    assert isinstance(expected, P.PlanRecord)
    _click_floor(browser, r, a)
    # the box shows the target planned, to its 0.1 mm (it showed 1 mm)
    WebDriverWait(browser, WAIT_S).until(lambda d: _input_value(d, "target r [m]") == f"{round(r, 4):.4f}")
    plan = _wait(browser, ".st-key-plan", f"{expected.meta['R_m']:.4f}")
    assert f"{expected.meta['beta_deg']:.4f}" in plan.text
    assert f"{expected.predicted['r_m']:.4f}" in plan.text
    _wait(browser, ".st-key-throw3d .js-plotly-plot .gl-container canvas")

    # a click outside the shading is refused with the adapter's reason and a target to try
    r2, a2 = _grid_point(grid, False, 2.1, 0.0)
    refused = P.plan_target(model, {**P.floor_target(r2, a2), **h})
    assert isinstance(refused, P.Refusal)
    _click_floor(browser, r2, a2)
    box = _wait(browser, ".st-key-refusal", refused.reason[:60])
    assert "refused" in box.text
    button = _wait(browser, ".st-key-refusal button", "plan the nearest target that plans")

    # the suggestion is clickable and plans
    button.click()
    _wait(browser, ".st-key-plan", "endpoint meta parameters")
    shot = os.environ.get("DMPMANIFOLD_APP_SCREENSHOT")
    if shot:
        time.sleep(2)  # let WebGL finish drawing the scene
        browser.save_screenshot(str(Path(shot)))

