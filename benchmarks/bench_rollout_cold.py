"""A batch of roll-outs in one call of a fresh process, against the fresh-memory fill of the same size.

Run: python benchmarks/bench_rollout_cold.py [--runs 5] [--n-goals 10000]

Each measurement runs in its own fresh Python process (``subprocess``), because the cost
being measured is the first write to freshly mapped memory. Each round runs the modes in a new
random order. Each mode is measured in two states of the machine's memory (``--memory``):

* ``host-cold``: the child sleeps 3 s before the timed call. This machine is a Firecracker
  guest booted with free page reporting (``page_reporting.page_reporting_order=11`` in
  /proc/cmdline): about a second after a process frees memory, the guest kernel hands it back to
  the host, and the next first touch of it faults through to the host (measured here: a 600 MB
  fill takes ~0.1 s right after the same size was freed, 0.6-1.0 s after 1-5 s of rest).
  This is the fresh memory a new process usually meets on this machine.
* ``guest-backed``: just before the timed call the child writes and frees a block larger than
  the output, so the kernel hands the call pages the host still backs. The call still maps
  fresh memory that the kernel must zero and fault in, page by page: this is what a fresh
  process meets on a bare-metal machine.

The limit (the fill) is measured in the same state as the call.
Per process: fit the 5 s / 1 kHz 3-D demo (this builds and caches the roll-out operator),
then time ONE call of ``DMP.rollout`` of ``n_goals`` goals. Modes:

* ``fill32`` / ``fill64``: the limit, ``np.empty((n, 5001, 3), dtype); a[...] = 1.0``;
* ``fill32x2``: the same fill by two threads (the roll-out's GEMM uses both cores: the fair limit for it);
* ``pos32``: ``rollout(goal=G, fields=("position",), dtype=np.float32)`` (the goal: >= 50,000 roll-outs/s);
* ``pos64``: ``rollout(goal=G, fields=("position",))`` for half the goals (the same 600 MB; 10,000 in
  float64 would exceed MAX_ROLLOUT_VALUES), beside ``fill64`` of that size;
* ``tdmp32``: ``TDMP.rollout_fast(start, G, fields=("position",), dtype=np.float32)`` (the
  throwing data sets' path: a similarity transform of the typical motion per goal);
* ``out32``: into a caller's float32 buffer; the buffer is written once untimed (a caller that reuses it);
* ``default``: the historical call (position, velocity, acceleration in float64) for 1,000 goals
  (10,000 would exceed MAX_ROLLOUT_VALUES).

The machine has 2 cores shared with other work: the spread is printed, compare ratios within a run.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import numpy as np

from dmpmanifold._blas import describe_blas

CHILD = r"""
import json, sys, threading, time
import numpy as np
mode, n, memory = sys.argv[1], int(sys.argv[2]), sys.argv[3]
from dmpmanifold.dmp import DMP, TDMP, minimum_jerk_arc
t, y = minimum_jerk_arc(duration=5.0, dt=0.001)
dmp = DMP(3, 30, 150.0, 24.9, tau=5.0).fit(t, y)
if mode == "tdmp32":
    tdmp = TDMP(t, y, n_basis=30, K=150.0, D=24.9, tau=5.0)
    tdmp.typical_rollout()  # its cached typical motion, once per process
goals = y[-1] + np.random.default_rng(0).uniform(-0.3, 0.3, (n, 3))
n_steps = t.shape[0]
if mode == "out32":
    buf = np.empty((n, n_steps, 3), np.float32)
    buf[...] = 0.0  # the caller's buffer, already written once
if mode == "default":
    goals = goals[:1000]
if mode in ("pos64", "fill64"):  # 10,000 float64 positions (1.2 GB) exceed MAX_ROLLOUT_VALUES
    goals = goals[: n // 2]
n_bytes = len(goals) * n_steps * 3 * (4 if "32" in mode else 8) * (3 if mode == "default" else 1)
if memory == "host-cold":
    time.sleep(3.0)  # what this process freed so far goes back to the host (free page reporting)
else:  # guest-backed: leave pages the host backs on the kernel's free lists
    scratch = np.empty(int(n_bytes * 1.1) // 8)
    scratch.fill(0.0)
    del scratch
t0 = time.perf_counter()
if mode.startswith("fill"):
    a = np.empty((len(goals), n_steps, 3), np.float32 if "32" in mode else np.float64)
    if mode.endswith("x2"):
        half = n // 2
        th = threading.Thread(target=a[:half].fill, args=(1.0,))
        th.start(); a[half:].fill(1.0); th.join()
    else:
        a[...] = 1.0
elif mode == "pos32":
    r = dmp.rollout(goal=goals, fields=("position",), dtype=np.float32)
elif mode == "tdmp32":
    r = tdmp.rollout_fast(y[0], goals, fields=("position",), dtype=np.float32)
elif mode == "pos64":
    r = dmp.rollout(goal=goals, fields=("position",))
elif mode == "out32":
    r = dmp.rollout(goal=goals, fields=("position",), out=buf)
elif mode == "default":
    r = dmp.rollout(goal=goals)
sec = time.perf_counter() - t0
print(json.dumps({"mode": mode, "sec": sec, "n": len(goals)}))
"""

MODES = ("fill32", "fill32x2", "pos32", "tdmp32", "out32", "fill64", "pos64", "default")


MEMORY_STATES = ("host-cold", "guest-backed")


def run_child(mode: str, n: int, memory: str) -> dict:
    res = subprocess.run([sys.executable, "-c", CHILD, mode, str(n), memory], capture_output=True, text=True,
                         check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def report(n: int, runs: int, memory: str, secs: dict[str, list[float]]) -> None:
    print(f"\n== memory {memory}: {n:,} goals x 5001 samples x 3 dims, one call per fresh process, "
          f"{runs} processes per mode (2 shared cores: spread shown)")
    print(f"{'mode':<9} {'MB':>7} {'min s':>8} {'median s':>9} {'max s':>8} {'roll-outs/s (median)':>21}")
    for m in MODES:
        s = np.array(secs[m])
        count = 1000 if m == "default" else (n // 2 if m in ("pos64", "fill64") else n)
        mb = count * 5001 * 3 * (4 if "32" in m else 8) * (3 if m == "default" else 1) / 1e6
        rate = "" if m.startswith("fill") else f"{count / np.median(s):>21,.0f}"
        print(f"{m:<9} {mb:7.0f} {s.min():8.3f} {np.median(s):9.3f} {s.max():8.3f} {rate}")
    med = {m: float(np.median(secs[m])) for m in MODES}
    rate32 = n / med["pos32"]
    fill_rate = n / med["fill32x2"]
    print(f"float32 positions: {rate32:,.0f} roll-outs/s (goal >= 50,000: {'met' if rate32 >= 50_000 else 'MISSED'}); "
          f"time / fill of the same 600 MB: {med['pos32'] / med['fill32']:.2f}x (1 thread), "
          f"{med['pos32'] / med['fill32x2']:.2f}x (2 threads)")
    print(f"  the 2-thread fill alone allows {fill_rate:,.0f} roll-outs/s of this size"
          f"{'' if fill_rate >= 50_000 else ': the goal is beyond this memory state'}")
    print(f"TDMP.rollout_fast float32 positions: {n / med['tdmp32']:,.0f} roll-outs/s")
    print(f"float64 positions ({n // 2:,} goals): {n // 2 / med['pos64']:,.0f} roll-outs/s; time / fill of the same size: "
          f"{med['pos64'] / med['fill64']:.2f}x")
    print(f"into a reused out= buffer: {n / med['out32']:,.0f} roll-outs/s")
    print(f"default call (3 fields, float64), 1,000 goals: {1000 / med['default']:,.0f} roll-outs/s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="fresh processes per mode and memory state")
    parser.add_argument("--n-goals", type=int, default=10_000)
    parser.add_argument("--memory", choices=MEMORY_STATES + ("both",), default="both",
                        help="the state of the machine's free memory before the call (see the module docstring)")
    args = parser.parse_args()
    n = args.n_goals
    states = MEMORY_STATES if args.memory == "both" else (args.memory,)
    try:
        with open("/proc/cmdline") as f:
            cmdline = f.read()
    except OSError:  # not Linux
        cmdline = ""
    reporting = [w for w in cmdline.split() if w.startswith("page_reporting")]
    print(describe_blas())
    print(f"kernel free page reporting: {' '.join(reporting) if reporting else 'not on the kernel command line'}")
    secs = {st: {m: [] for m in MODES} for st in states}
    rng = np.random.default_rng(0)
    for _ in range(args.runs):
        for st in states:
            for m in rng.permutation(MODES):
                secs[st][str(m)].append(run_child(str(m), n, st)["sec"])
    for st in states:
        report(n, args.runs, st, secs[st])


if __name__ == "__main__":
    main()
