"""The planner page's server-side costs (issue 14): what a click waits for, against typing the command.

Run: python benchmarks/bench_app.py
- start-up: the built-in models (the throw's default kernel map on 125 throws, the nine-member
  library on 9 x 343 throws), what ``dmpmanifold app`` without ``--model`` trains;
- one click's planning (:func:`dmpmanifold.app.planning.plan_target`: the adapter's plan, the
  joint trajectory, the arm's poses and the ball's flight), single map and library; a refused
  click with its suggestion; the floor's shading (every grid target planned at once);
- the whole page script (Streamlit's headless test runner, every figure built), per rerun;
- the downloads (CSV, JointTrajectory JSON and YAML);
- the peer: the same target typed as ``dmpmanifold adapt --json`` (a new process that loads the
  model), and 100 ms, the delay a person stops perceiving as instant (the limit a click aims at).
The browser's drawing (Plotly, WebGL in software under headless Chromium) is not timed here:
it depends on the client machine; the end-to-end test only waits for it.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dmpmanifold.app import planning as P

INSTANT_S = 0.1  # a response within ~0.1 s reads as instant (Card, Moran & Newell; Nielsen)


def median_s(fn, repeats: int, warmups: int = 2) -> tuple[float, float, float]:
    for _ in range(warmups):
        fn()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), min(times), max(times)


def show(label: str, m: tuple[float, float, float], ref: float | None = None) -> None:
    med, lo, hi = m
    ratio = f"  ({ref / med:.1f}x faster than adapt)" if ref else ""
    print(f"{label:58s} median {1e3 * med:9.1f} ms  [min {1e3 * lo:.1f}, max {1e3 * hi:.1f}]"
          f"  {med / INSTANT_S:5.2f} x the 100 ms limit{ratio}")


def main() -> None:
    # a typo or --help must not start a run of minutes: arguments are parsed, and refused
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    t = time.perf_counter()
    single, library = P.default_models()
    print(f"start-up: the built-in models trained in {time.perf_counter() - t:.2f} s")

    with tempfile.TemporaryDirectory() as tmp:
        single.adapter.model.save(Path(tmp) / "model")
        tgt = single.default_target
        cmd = [sys.executable, "-m", "dmpmanifold", "adapt", "--model", str(Path(tmp) / "model"),
               "--r-m", str(tgt["r_m"]), "--alpha-deg", str(tgt["alpha_deg"]), "--h-m", str(tgt["h_m"]), "--json"]
        adapt = median_s(lambda: subprocess.run(cmd, check=True, capture_output=True), 5, warmups=1)
    show("peer: `dmpmanifold adapt --json` (new process)", adapt)

    show("click, single map: plan_target", median_s(lambda: P.plan_target(single, single.default_target), 20),
         adapt[0])
    lt = {"r_m": 1.3, "alpha_deg": 40.0}
    show("click, library: plan_target (member choice, refine 1)", median_s(lambda: P.plan_target(library, lt), 20),
         adapt[0])
    grid = P.support_grid(single)
    far = {**single.default_target, "r_m": 2.2}
    show("refused click with its suggestion (single map)", median_s(lambda: P.plan_target(single, far, grid), 10))
    show("floor shading, single map (14,048 points; in-hull ones planned)", median_s(lambda: P.support_grid(single), 10))
    show("floor shading, library (9 members; held points planned to the tolerance)", median_s(lambda: P.support_grid(library), 10))

    rec = P.plan_target(single, single.default_target)
    for key in P.DOWNLOAD_NAMES:
        show(f"download {P.DOWNLOAD_NAMES[key]}", median_s(lambda k=key: P.plan_downloads(rec, (k,)), 3, warmups=1))

    try:
        from streamlit.testing.v1 import AppTest
    except ImportError:
        print("(streamlit missing: the page script is not timed; pip install -e '.[app]')")
        return
    from dmpmanifold.app import server

    server.set_models([single, library])
    for index, model in enumerate((single, library)):
        at = AppTest.from_file(str(server.PAGE), default_timeout=120)
        at.session_state["task"] = index  # the selector holds the model's place
        at.run()
        show(f"page script rerun, task {index} (all figures built)", median_s(lambda: at.run(), 5, warmups=1), adapt[0])


if __name__ == "__main__":
    main()
