"""Screenshot of the planner's page for the README: ``docs/figures/app_planner.png``.

Starts ``dmpmanifold app`` (the built-in models, or ``--model``) on a free port, opens the page
in headless Chromium at a target given in the address (``?task=&r_m=&alpha_deg=``), waits for
the plan and the 3-D scene to be drawn (the page draws over a websocket after loading), and
saves the window. Needs Debian's ``chromium`` and ``chromium-driver`` and the test extra
(Selenium)::

    .venv/bin/python tools/screenshot_app.py                          # the library, r 1.3 m, alpha 40 deg
    .venv/bin/python tools/screenshot_app.py --task 0 --r-m 1.1 --alpha-deg 5 --h-m 0.9 --out single.png
"""

from __future__ import annotations

import argparse
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", action="append", help="model folder(s) (default: the built-in models)")
    p.add_argument("--task", type=int, default=1, help="task's place in the selector, 0-based (default 1: the library)")
    p.add_argument("--r-m", type=float, default=1.3, help="target r [m]")
    p.add_argument("--alpha-deg", type=float, default=40.0, help="target alpha [deg]")
    p.add_argument("--h-m", type=float, help="endpoint height [m] (maps that take it)")
    p.add_argument("--out", default=str(ROOT / "docs" / "figures" / "app_planner.png"))
    p.add_argument("--width", type=int, default=1500)
    p.add_argument("--height", type=int, default=2250)
    args = p.parse_args(argv)

    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    chromium, driver_exe = shutil.which("chromium"), shutil.which("chromedriver")
    if not chromium or not driver_exe:
        print("needs chromium and chromedriver (apt-get install chromium chromium-driver)", file=sys.stderr)
        return 2
    port = _free_port()
    exe = Path(sys.executable).with_name("dmpmanifold")
    cmd = [str(exe)] if exe.is_file() else [sys.executable, "-m", "dmpmanifold"]
    cmd += ["app", "--port", str(port)] + [a for m in (args.model or []) for a in ("--model", m)]
    server = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    driver = None
    try:
        deadline = time.monotonic() + 180
        while True:
            if server.poll() is not None:
                print(server.stderr.read().decode(errors="replace"), file=sys.stderr)
                return 1
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/_stcore/health", timeout=2):
                    break
            except OSError:
                if time.monotonic() > deadline:
                    print("the app did not start", file=sys.stderr)
                    return 1
                time.sleep(0.5)
        opts = webdriver.ChromeOptions()
        for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", f"--window-size={args.width},{args.height}",
                  "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--hide-scrollbars"):
            opts.add_argument(a)
        opts.binary_location = chromium
        driver = webdriver.Chrome(service=Service(driver_exe), options=opts)
        query = f"task={args.task}&r_m={args.r_m}&alpha_deg={args.alpha_deg}" + (f"&h_m={args.h_m}" if args.h_m else "")
        driver.get(f"http://127.0.0.1:{port}/?{query}")
        wait = WebDriverWait(driver, 240, poll_frequency=0.5)
        wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, ".st-key-plan, .st-key-refusal"))
        if driver.find_elements(By.CSS_SELECTOR, ".st-key-plan"):  # a refusal draws no 3-D scene
            wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, ".st-key-throw3d .js-plotly-plot .gl-container canvas"))
        else:
            wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, ".st-key-floor .js-plotly-plot"))
        time.sleep(4)  # WebGL in software finishes the scene after the element exists
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        driver.save_screenshot(str(out))
        print(f"wrote {out}")
        return 0
    finally:
        if driver is not None:
            driver.quit()
        server.terminate()
        try:
            server.wait(timeout=15)
        except subprocess.TimeoutExpired:
            server.kill()


if __name__ == "__main__":
    sys.exit(main())
