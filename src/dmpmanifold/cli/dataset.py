"""``dmpmanifold dataset``: simulate a data set of throws and write it as CSV or Parquet.

``--flight`` names the throw executor (:func:`~dmpmanifold.tasks.throw.executors.executor_for`),
``--jobs`` is its number of worker processes (``mujoco``, ``cell``); its name goes into the
file's metadata. ``--seed`` draws the design's endpoints (``uniform``, ``robot_test``);
``--cell-seed`` seeds the robot cell's throw-to-throw variation (``--flight cell`` only, the
one executor here that draws noise; default 0, recorded as ``cell_seed``): throw ``i`` draws
from ``default_rng([cell_seed, i])``, as ``simulate --flight cell --seed`` does for its trials.

By default the throw's library of typical throws (:mod:`dmpmanifold.tasks.throw.members`) is
thrown: each member's design over its own (turned) box, one table with a ``member`` column
naming the member of each row (``dmpmanifold fit`` then fits a library, whose union reaches the
paper's whole landing region). ``--member NAME`` throws one member; ``--member single`` the
paper's single typical throw, the data of the paper's original study (one map, chained
``fit`` -> ``adapt --h-m``/``evaluate``). The library is thrown by the analytic flight models
over factorial or uniform designs; an executor (``--flight mujoco``) and the paper's robot
designs (``robot``, ``robot_test``) throw the single typical throw, the one the paper's robot
threw, and the output line says so.

``--task NAME`` simulates another task's data instead: a built-in task (``strike``) or one
registered by name (:func:`~dmpmanifold.core.task.register_task`, the entry-point group
``dmpmanifold.tasks``) with a forward model, over a ``factorial`` (``--q``) or ``uniform``
(``--n``, ``--seed``) design of its meta box, by the simulator ``reproduce --task`` draws its
data sets with (:mod:`._tasks`): the file holds the very table of the Python call
(``simulate_strike_dataset("factorial", q=8)``); ``--q`` is one value for every meta axis or one
per axis in the task's order (``--q 25 5`` is ``q=(25, 5)``). ``--task throw`` is the throw, as without
``--task``. The throw's own flags are refused with another task, and so is a task file or a
task without a forward model: their data are measured on the robot. ``--executor NAME`` runs
the task's runs by an executor its package declares (``EXECUTORS``, found through the task:
:func:`._tasks.task_executors`; ``--task strike --executor cell`` is its MuJoCo cell), default
``forward``, the forward model; the throw's executor is ``--flight``. Runs without an outcome
are dropped and counted by reason, as the throw's: in the output line (one more line per reason,
with its first run) and as ``n_failed`` and ``failed_reasons`` (``{reason class: count}``, from
:func:`~dmpmanifold.core.executor.execute_table`'s ``failures``) in the file's metadata.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from ..tasks.throw.designs import DESIGNS, MAX_DESIGN_TUPLES, factorial_size, refuse_unused_design_args
from ..data.designs import check_seed
from ..errors import ValidationError
from ..tasks.throw.flight import CELL_FLIGHT, THROW_MODELS as FLIGHT_MODELS
from ._commands import COMMAND_HELP
from ._common import check_file_output, check_int_range, check_jobs
from ._tasks import THROW

SINGLE = "single"
"""``--member`` value of the paper's single typical throw."""
MEMBER_DESIGNS: tuple[str, ...] = ("factorial", "uniform")


def default_member(flight: str, design: str) -> str:
    """``all`` (the library) where it can be thrown: an analytic flight model and a member design.

    Otherwise :data:`SINGLE`: the executors (the MuJoCo cell) and the robot designs exist for
    the paper's single typical throw.
    """
    from ..tasks.throw.task import TASK_FLIGHTS

    return "all" if flight in TASK_FLIGHTS and design in MEMBER_DESIGNS else SINGLE


def require_design_args(design: str, *, q: int | None, n: int | None, seed: int | None,
                        per_member: bool = False, runs: str = "throws") -> None:
    """Refuse a missing argument the design draws with, by the flag the user types.

    ``factorial`` needs ``--q``, ``uniform`` ``--n`` and ``--seed``; ``robot`` takes nothing and
    ``robot_test``'s ``--seed`` has a default. Checked before any throw (the single throw's
    :func:`~dmpmanifold.tasks.throw.designs.make_design` would name its own arguments, and
    both of uniform's, however many were given). ``runs`` names what the rows are (another
    task's are no throws).

    Raises
    ------
    ValidationError
        ``--design <name> needs --<flag> (<what it is>)[ and --<flag> (...)]``, only the missing.
    """
    each = " per member" if per_member else ""
    what = {"q": f"values per axis{each}", "n": f"number of {runs}{each}",
            "seed": f"the random draw of each member's {runs}" if per_member else f"the random draw of the {runs}"}
    given = {"q": q, "n": n, "seed": seed}
    needs = {"factorial": ("q",), "uniform": ("n", "seed")}.get(design, ())
    missing = [k for k in needs if given[k] is None]
    if missing:
        raise ValidationError(f"--design {design} needs " + " and ".join(f"--{k} ({what[k]})" for k in missing))


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("dataset", help=COMMAND_HELP["dataset"])
    p.add_argument("--task", metavar="NAME",
                   help="the task to simulate: throw (the default) or a built-in or registered task with a forward "
                        "model, e.g. strike (--design factorial --q Q, or uniform --n N --seed S; the throw's --flight, "
                        "--member, --library, --cell-seed, --scheduler and --jobs are refused with it); a task file's "
                        "data are measured on the robot, not simulated")
    # None, not the default, when not typed: with another --task a throw flag is refused, not ignored
    p.add_argument("--flight", choices=FLIGHT_MODELS, default=None, help="the throw's flight model or executor "
                   "(default: ballistic; mujoco: the simulated cell)")
    p.add_argument("--design", choices=DESIGNS, required=True, help="data-set design over the meta box (robot, "
                   "robot_test: the throw only)")
    # space-separated, as the Python call's tuple q=(25, 5): commas are reproduce --sizes' list of
    # several sizes, another meaning
    p.add_argument("--q", type=int, nargs="+", metavar="Q",
                   help="factorial: values per axis (q^3 throws, per member with --member); a --task with m meta "
                        "parameters takes one Q for every axis (q^m runs) or one per axis in the task's order "
                        "(--task strike --q 25 5: 25 tau_s x 5 psi_deg, as q=(25, 5) in Python)")
    p.add_argument("--n", type=int, help="uniform: number of tuples (per member with --member)")
    p.add_argument("--seed", type=int, help="uniform/robot_test: random seed")
    p.add_argument("--out", required=True, help="output file, .csv or .parquet")
    p.add_argument("--executor", metavar="NAME", default=None,
                   help="--task NAME: what runs the task's runs, by a name its package offers (--task strike: cell, "
                        "the MuJoCo cell); default forward, the task's forward model. The throw's is --flight")
    p.add_argument("--jobs", type=int, default=None, help="worker processes for --flight mujoco or cell (default 1; "
                   "results do not depend on it)")
    p.add_argument("--cell-seed", type=int, default=None, metavar="N",
                   help="--flight cell: seed of the cell's throw-to-throw variation, a non-negative integer (default "
                        "0; throw i draws from default_rng([N, i]), as simulate --flight cell --seed N); recorded as "
                        "cell_seed in the file's metadata. --seed draws the design, not this noise")
    p.add_argument("--member", default=None, metavar="NAME|all|single",
                   help="every member of the throw's library (all, the default for analytic flight models with a "
                        "factorial or uniform design; a 'member' column names each row's), one member (e.g. far_c0), "
                        "or the paper's single typical throw (single; the only one for --flight mujoco and the robot designs)")
    p.add_argument("--library", action="store_true", help="the whole library: the same as --member all")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the --flight mujoco throws on this running Dask scheduler's workers (needs the "
                        "dask extra; same bytes as a local run); --jobs is then ignored: the cluster's worker "
                        "threads set how many throws run at once")
    p.set_defaults(func=run)
    return p


def _one_q(q: int | list[int] | tuple[int, ...] | None) -> int | tuple[int, ...] | None:
    """``--q`` as the Python API takes it: one value an int, several a tuple (one per meta axis)."""
    if q is None or isinstance(q, int):
        return q
    return int(q[0]) if len(q) == 1 else tuple(int(v) for v in q)


def run(args: argparse.Namespace) -> int:
    args.q = _one_q(args.q)
    task = getattr(args, "task", None)
    if task is not None and task != THROW:
        return _run_task(args)
    if getattr(args, "executor", None) is not None:
        # the throw's executors are its flights: one flag for them, not two
        raise ValidationError(f"--executor {args.executor} chooses what runs a --task NAME's data; the throw's is "
                              f"--flight ({', '.join(FLIGHT_MODELS)})")
    if isinstance(args.q, tuple):
        # the throw's designs take one q for its three axes (R, beta, h)
        raise ValidationError(f"--q takes one value for the throw (q^3 throws), got {len(args.q)} "
                              f"({' '.join(map(str, args.q))}); one value per meta axis is for --task NAME")
    return _run_throw(args)


def _run_throw(args: argparse.Namespace) -> int:
    """The throw's data set (no ``--task``, or ``--task throw``)."""
    from ..data.tables import TABLE_SUFFIXES, write_table

    if args.flight is None:
        args.flight = "ballistic"
    if args.jobs is None:
        args.jobs = 1
    check_jobs(args.jobs)
    cell_seed = getattr(args, "cell_seed", None)
    if cell_seed is not None:
        if args.flight != CELL_FLIGHT:
            # as an unused design argument: recorded, it would claim to have drawn noise that no throw drew
            raise ValidationError(f"--flight {args.flight} does not use --cell-seed: only --flight cell draws "
                                  "throw-to-throw noise")
        check_seed(cell_seed, "--cell-seed")
    if args.library and args.member not in (None, "all"):
        raise ValidationError(f"--library is --member all; it contradicts --member {args.member}")
    member = "all" if args.library else (args.member or default_member(args.flight, args.design))
    # refuse a bad size or output path before minutes of simulation, not after
    if args.design == "factorial" and args.q is not None:
        factorial_size(args.q)
    if args.design == "uniform" and args.n is not None and args.n > MAX_DESIGN_TUPLES:
        raise ValidationError(f"--n {args.n:,} is above the limit of {MAX_DESIGN_TUPLES:,} tuples")
    scheduler = getattr(args, "scheduler", None)
    if scheduler is not None and (member != SINGLE or args.flight != "mujoco"):
        # the analytic flight models are vectorised in this process: nothing to send
        raise ValidationError("--scheduler sends MuJoCo throws to a cluster; it needs --flight mujoco "
                              "(and the single throw, not --member/--library)")
    if member != SINGLE:
        return _run_members(args, member)
    refuse_unused_design_args(args.design, q=args.q, n=args.n, seed=args.seed, as_flags=True)
    require_design_args(args.design, q=args.q, n=args.n, seed=args.seed)
    if args.seed is not None:  # named as typed: the design's own check would say "seed"
        check_seed(args.seed, "--seed")
    check_file_output(args.out, "--out", "data table", suffixes=TABLE_SUFFIXES)

    from .._distributed import use_scheduler
    from ..tasks.throw.dataset import simulate_dataset
    from ..tasks.throw.executors import executor_for

    # the cell's noise seed only where --flight cell is thrown (refused above for any other flight)
    options = {"seed": 0 if cell_seed is None else int(cell_seed)} if args.flight == CELL_FLIGHT else {}
    executor = executor_for(args.flight, n_jobs=args.jobs, **options)
    with use_scheduler(scheduler):  # connects (or fails, exit 2) before any throw
        df, meta = simulate_dataset(args.design, q=args.q, n=args.n, seed=args.seed, executor=executor)
    path = write_table(df, args.out, meta)
    failures = df.attrs.get("failures") or {}
    failed = ""
    if meta.get("n_failed"):
        by_class = ", ".join(f"{f['count']} {cls}" for cls, f in failures.items())
        failed = f", {meta['n_failed']} failed throw(s) dropped" + (f": {by_class}" if by_class else "")
    noise = f" seed {meta['cell_seed']}" if "cell_seed" in meta else ""
    print(f"wrote {len(df)} throws of the paper's single typical throw ({args.design}, {executor.name}{noise}{failed}) "
          f"to {path}")
    for cls, f in failures.items():
        # the class says what went wrong; the first throw's own words say how (blob sizes, times)
        shown = " ".join(str(f["first_reason"]).split()) or "(no reason given)"
        print(f"  {cls}: {f['count']} throw(s); the first, throw {f['first_throw']} of the design (R = "
              f"{f['first_R_m']:.3f} m, beta = {f['first_beta_deg']:.2f} deg, h = {f['first_h_m']:.3f} m): {shown}")
    return 0


def _run_members(args: argparse.Namespace, member: str) -> int:
    """``--member NAME|all``: the members' throws under an analytic flight model, one table."""
    from ..data.tables import TABLE_SUFFIXES, write_table
    from ..tasks.throw.members import library_dataset, member_names
    from ..tasks.throw.task import TASK_FLIGHTS

    names = member_names(member, also=("all", SINGLE), flag="--member")
    if args.flight not in TASK_FLIGHTS:
        raise ValidationError(f"--member throws with an analytic flight model ({', '.join(TASK_FLIGHTS)}), "
                              f"not --flight {args.flight}")
    if args.design not in MEMBER_DESIGNS:
        raise ValidationError(f"--member takes --design {' or '.join(MEMBER_DESIGNS)}, not {args.design}")
    # as make_design refuses them for the single throw: an ignored --seed (or --n, --q) would be
    # recorded as if it had drawn the data
    refuse_unused_design_args(args.design, q=args.q, n=args.n, seed=args.seed, as_flags=True)
    require_design_args(args.design, q=args.q, n=args.n, seed=args.seed, per_member=True)
    if args.seed is not None:
        check_seed(args.seed, "--seed")
    check_file_output(args.out, "--out", "data table", suffixes=TABLE_SUFFIXES)
    df, meta = library_dataset(names, args.flight, args.design, q=args.q or 2, n=args.n, seed=args.seed or 0)
    path = write_table(df, args.out, meta)
    print(f"wrote {len(df)} throws of {len(names)} member(s) ({args.design}, {args.flight}) to {path}")
    return 0


# the throw's flags, by attribute: given with another --task they would be ignored (or recorded
# as if they had made the data), so they are refused by the flag typed
_THROW_ONLY = (("flight", "--flight"), ("member", "--member"), ("library", "--library"),
               ("cell_seed", "--cell-seed"), ("scheduler", "--scheduler"), ("jobs", "--jobs"))


def _max_factorial_q(m: int) -> int:
    """The largest ``q`` with ``q**m`` at most :data:`~dmpmanifold.data.designs.MAX_DESIGN_ROWS`."""
    from ..data.designs import MAX_DESIGN_ROWS

    q = int(round(MAX_DESIGN_ROWS ** (1.0 / m)))
    while q ** m > MAX_DESIGN_ROWS:  # integers: the float root may be one off either way
        q -= 1
    while (q + 1) ** m <= MAX_DESIGN_ROWS:
        q += 1
    return q


def _q_text(q: int | tuple[int, ...]) -> str:
    """``--q`` as typed: ``8``, ``25 5``."""
    return " ".join(map(str, q)) if isinstance(q, tuple) else str(q)


def _check_q_per_axis(q: tuple[int, ...], task: Any) -> None:
    """Refuse ``--q`` values per axis that are not one per meta axis, below 2, or too many runs together.

    Raises
    ------
    ValidationError
        Named by the flag, with the task's axes (``tau_s, psi_deg``) and the accepted range.
    """
    from ..data.designs import MAX_DESIGN_ROWS
    from ..study.task_study import MAX_Q

    axes = tuple(task.meta_space.names)
    m = len(axes)
    if len(q) != m:
        raise ValidationError(f"--q takes one value for every meta axis or one per axis, {m} for task {task.name!r} "
                              f"({', '.join(axes)}); got {len(q)} ({_q_text(q)})")
    # the task study's limit of values along an axis (the strike's simulator has it too, and
    # named the value q[1]): a data set the study could draw. Two or more axes, so one q
    # (q^m runs) never takes more than this either
    most = min(MAX_Q, MAX_DESIGN_ROWS // 2 ** (m - 1))
    for axis, v in zip(axes, q):
        if not 2 <= v <= most:
            raise ValidationError(f"--q {_q_text(q)}: values along {axis} must be in 2 .. {most:,}, got {v}")
    runs = math.prod(q)  # Python ints: no overflow
    if runs > MAX_DESIGN_ROWS:
        raise ValidationError(f"--q {_q_text(q)} makes {' x '.join(map(str, q))} = {runs:,} runs of task "
                              f"{task.name!r}, above the limit of {MAX_DESIGN_ROWS:,}")


def _run_task(args: argparse.Namespace) -> int:
    """``--task NAME``: a data set of a built-in or registered task, by its data simulator."""
    from .. import __version__
    from ..data.designs import MAX_DESIGN_ROWS
    from ..data.tables import TABLE_SUFFIXES, write_table
    from ._tasks import FORWARD, executor_simulator_of, resolve_simulated_task

    given = [flag for attr, flag in _THROW_ONLY if getattr(args, attr, None) not in (None, False)]
    if args.design not in MEMBER_DESIGNS:
        given.append(f"--design {args.design}")
    if given:
        verb = "applies" if len(given) == 1 else "apply"
        flags = given[0] if len(given) == 1 else f"{', '.join(given[:-1])} and {given[-1]}"
        raise ValidationError(f"{flags} only {verb} to the throw, not to --task {args.task} (its data "
                              "take --design factorial --q Q, or --design uniform --n N --seed S)")
    refuse_unused_design_args(args.design, q=args.q, n=args.n, seed=args.seed, as_flags=True)
    require_design_args(args.design, q=args.q, n=args.n, seed=args.seed, runs="runs")
    simulated = resolve_simulated_task(
        args.task, no_forward="so its data cannot be simulated: they are measured on the robot (docs/your_own_task.md)",
        task_file="--task {name} is a task file: it has no forward model to simulate data with; its data are "
                  "measured on the robot, a table that fit, analyze and evaluate take by --data (docs/your_own_task.md)")
    task = simulated.task
    # by name from the task's package (EXECUTORS), refused with the names it has before any run
    executor_name = FORWARD if args.executor is None else args.executor
    simulator, executor = executor_simulator_of(simulated, executor_name)
    # by the flag typed and with the task's own limit (q^m rows), before any run: the
    # simulator's check names its own argument (q), not the flag
    m = len(task.meta_space.names)
    if isinstance(args.q, tuple):
        _check_q_per_axis(args.q, task)
    else:
        check_int_range(args.q, "--q", 2, _max_factorial_q(m),
                        f"values per axis: task {task.name!r} has {m} meta parameters, q^{m} runs, at most "
                        f"{MAX_DESIGN_ROWS:,}")
    check_int_range(args.n, "--n", 1, MAX_DESIGN_ROWS, "number of runs")
    if args.seed is not None:
        check_seed(args.seed, "--seed")
    check_file_output(args.out, "--out", "data table", suffixes=TABLE_SUFFIXES)

    size = {"q": args.q} if args.design == "factorial" else {"n": args.n}  # q: an int or (q_1, ..., q_m)
    # the simulator's own default seed (0) for a factorial design, which draws nothing: the
    # same table as the Python call without a seed
    df = simulator(args.design, **size, seed=0 if args.seed is None else args.seed)
    n_failed = int(df.attrs.get("n_failed", 0) or 0)
    q = list(args.q) if isinstance(args.q, tuple) else args.q  # JSON's list: read back as such
    meta = {"task": task.name, "task_options": task.options(), "design": args.design, "q": q,
            "n": int(len(df)), "seed": args.seed, "package_version": __version__}
    if executor is not None:  # as n_failed: the forward model's data sets record what they always did
        meta["executor"] = executor_name
    # by reason class (execute_table's attrs; a task's own simulator may give none)
    failures = (df.attrs.get("failures") or {}) if n_failed else {}
    if n_failed:  # as the throw's: only then, so complete data sets record what they always did
        meta["n_failed"] = n_failed
        if failures:
            meta["failed_reasons"] = {cls: int(f["count"]) for cls, f in failures.items()}
    path = write_table(df, args.out, meta)
    failed = ""
    if n_failed:
        by_class = ", ".join(f"{f['count']} {cls}" for cls, f in failures.items())
        failed = f", {n_failed} failed run(s) dropped" + (f": {by_class}" if by_class else "")
    drawn = f"q {_q_text(args.q)}" if args.design == "factorial" else f"n {args.n}, seed {args.seed}"
    by = f", executor {executor_name}" if executor is not None else ""
    print(f"wrote {len(df)} runs of task {task.name!r} ({args.design}, {drawn}{by}{failed}) to {path}")
    for cls, f in failures.items():
        # the class says what went wrong; the first run's own words say how (the joint, the time)
        shown = " ".join(str(f.get("first_reason", "")).split()) or "(no reason given)"
        at = ", ".join(f"{name} = {f[f'first_{name}']:.6g}" for name in task.meta_space.names
                       if f"first_{name}" in f)
        print(f"  {cls}: {f['count']} run(s); the first, run {f.get('first_run')} of the design"
              + (f" ({at})" if at else "") + f": {shown}")
    return 0
