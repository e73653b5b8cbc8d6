"""The planner page's server-side costs (issue 14): what a click waits for, against typing the command.

Run: python benchmarks/bench_app.py [--counts | --yaml]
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

``--counts`` prints, instead of the timings, the counts docs/app.md quotes (deterministic, ~1 min):
the built-in library's floor points that some member's support holds and the shading leaves
out (every holding member's plan misses the outcome tolerance); the default single map's
refused floor points whose adapter's nearest supported target is refused itself, and its
training targets the adapter refuses; and how far a map without the endpoint height
(``fit --inputs r_m,alpha_deg --outputs R_m,beta_deg,h_m`` on the q = 4 factorial) lands the
centre of its training range, the page's first opening target.

``--yaml`` prints, instead of the timings above, the time to emit one JointTrajectory YAML (the
default single map's plan at its opening target, what the YAML download writes) with libyaml's
emitter, which ``dmpmanifold._yaml`` uses, and with PyYAML's pure-Python one (``yaml.safe_dump``
before 2026-12-23), and whether the two texts are equal (~30 s).
"""

from __future__ import annotations

import argparse
import contextlib
import io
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


def counts(single: P.LoadedModel, library: P.LoadedModel) -> None:
    """The counts of docs/app.md (no timing): see the module docstring."""
    import numpy as np

    from dmpmanifold.cli import main as cli
    from dmpmanifold.errors import RefusedTargetError

    lib_grid = P.support_grid(library)
    X = np.column_stack([lib_grid.r_m, lib_grid.alpha_deg])  # (n, 2) table units
    held = np.zeros(len(X), dtype=bool)
    for sup in library.adapter._supports.values():  # the union of the members' supports
        held |= sup.support.in_range(X) & sup.support.in_hull(X)
    left = held & ~lib_grid.supported
    print(f"library: {len(X)} floor grid points, {held.sum()} in some member's support, of which {left.sum()} "
          f"({100 * left.sum() / held.sum():.0f} %) not shaded (every holding member's plan misses the tolerance); "
          f"{(lib_grid.supported & ~held).sum()} shaded outside every support")

    grid = P.support_grid(single)
    h = single.default_target["h_m"]
    refused, nearest_refused, verdict = 0, 0, {}
    for i in np.flatnonzero(~grid.supported):
        x = {"r_m": float(grid.r_m[i]), "alpha_deg": float(grid.alpha_deg[i]), "h_m": h}
        try:
            P._adapter_plan(single, x)
            continue  # the shading and a plan disagree: not counted as refused
        except RefusedTargetError as exc:
            near = {n: float(exc.nearest[n]) for n in single.target_names}
        refused += 1
        key = tuple(near.values())
        if key not in verdict:  # the nearest is a training target: a few distinct ones
            verdict[key] = P._plans(single, near)
        nearest_refused += not verdict[key]
    ok = single.adapter._accepted_training()
    print(f"single map at h {h:.2f} m: {len(grid.x_m)} floor grid points, {grid.supported.sum()} shaded, "
          f"{refused} refused by a plan; the adapter's nearest target refused itself for {nearest_refused} of them "
          f"({len(verdict)} distinct nearest targets); training targets the adapter refuses: "
          f"{int((~ok).sum())} of {len(ok)}")

    with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(io.StringIO()):  # the commands' chatter
        d = Path(tmp)
        assert cli(["dataset", "--flight", "ballistic", "--design", "factorial", "--q", "4", "--member", "single",
                    "--out", str(d / "single.csv")]) == 0
        assert cli(["fit", "--data", str(d / "single.csv"), "--inputs", "r_m,alpha_deg",
                    "--outputs", "R_m,beta_deg,h_m", "--out", str(d / "map2d")]) == 0
        model = P.load_model(d / "map2d")
    s = model.adapter.support
    centre = dict(zip(s.names, 0.5 * (s.low + s.high)))
    batch = model.adapter.plan_many(np.array([centre["r_m"]]), np.deg2rad([centre["alpha_deg"]]), on_refusal="flag")
    miss = 100 * (batch.predicted_r_m[0] / centre["r_m"] - 1)
    print(f"map without h (q = 4 factorial): the centre r {centre['r_m']:.4f} m, alpha {centre['alpha_deg']:.3f} deg "
          f"lands {miss:+.1f} % in r ({'refused' if batch.refused[0] else 'planned'}); the page opens on "
          f"{model.default_target}")


def yaml_emitters(single: P.LoadedModel) -> None:
    """The YAML download's emitter, libyaml's against PyYAML's pure-Python one, on the same message."""
    import yaml

    from dmpmanifold._yaml import SAFE_DUMPER
    from dmpmanifold.tasks.throw.adaptation.export import plan_joint_message

    message = plan_joint_message(P.plan_target(single, single.default_target).plan)
    texts = {}
    for label, dumper in (("libyaml's emitter (yaml.CSafeDumper)", SAFE_DUMPER),
                          ("PyYAML's pure-Python emitter (yaml.SafeDumper)", yaml.SafeDumper)):
        texts[label] = yaml.dump(message, Dumper=dumper, sort_keys=False)
        show(f"JointTrajectory YAML, {label}",
             median_s(lambda d=dumper: yaml.dump(message, Dumper=d, sort_keys=False), 3, warmups=0))
    a, b = texts.values()
    print(f"the same text: {a == b} ({len(a) / 1e6:.1f} MB, {len(message['points'])} points)")


def main() -> None:
    # a typo or --help must not start a run of minutes: arguments are parsed, and refused
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", action="store_true",
                    help="print the counts docs/app.md quotes (deterministic, ~1 min) instead of the timings")
    ap.add_argument("--yaml", action="store_true",
                    help="print the JointTrajectory YAML's emit time, libyaml's emitter against PyYAML's pure-Python "
                         "one (~30 s), instead of the timings")
    args = ap.parse_args()
    if args.counts:
        counts(*P.default_models())
        return
    if args.yaml:
        yaml_emitters(P.default_models()[0])
        return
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
