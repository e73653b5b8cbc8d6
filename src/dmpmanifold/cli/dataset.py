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
"""

from __future__ import annotations

import argparse

from ..tasks.throw.designs import DESIGN_ARGS, DESIGNS, MAX_DESIGN_TUPLES, factorial_size
from ..data.designs import check_seed
from ..errors import ValidationError
from ..tasks.throw.flight import CELL_FLIGHT, THROW_MODELS as FLIGHT_MODELS
from ._commands import COMMAND_HELP
from ._common import check_file_output, check_jobs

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
                        per_member: bool = False) -> None:
    """Refuse a missing argument the design draws with, by the flag the user types.

    ``factorial`` needs ``--q``, ``uniform`` ``--n`` and ``--seed``; ``robot`` takes nothing and
    ``robot_test``'s ``--seed`` has a default. Checked before any throw (the single throw's
    :func:`~dmpmanifold.tasks.throw.designs.make_design` would name its own arguments, and
    both of uniform's, however many were given).

    Raises
    ------
    ValidationError
        ``--design <name> needs --<flag> (<what it is>)[ and --<flag> (...)]``, only the missing.
    """
    each = " per member" if per_member else ""
    what = {"q": f"values per axis{each}", "n": f"number of throws{each}",
            "seed": "the random draw of each member's throws" if per_member else "the random draw of the throws"}
    given = {"q": q, "n": n, "seed": seed}
    needs = {"factorial": ("q",), "uniform": ("n", "seed")}.get(design, ())
    missing = [k for k in needs if given[k] is None]
    if missing:
        raise ValidationError(f"--design {design} needs " + " and ".join(f"--{k} ({what[k]})" for k in missing))


def refuse_unused_design_flags(design: str, *, q: int | None, n: int | None, seed: int | None) -> None:
    """Refuse a flag (given, not None) that ``--design`` does not draw with, by the flags typed.

    As :func:`~dmpmanifold.tasks.throw.designs.refuse_unused_design_args` (an ignored seed
    would be recorded as if it had drawn the data), whose message names the library's
    arguments (``design 'robot' does not use seed``), not the flags the user typed.

    Raises
    ------
    ValidationError
        ``--design <name> does not use --<flag>: it takes --<flag>[, --<flag>]``.
    """
    takes = DESIGN_ARGS.get(design, ("q", "n", "seed"))
    unused = [k for k, v in (("q", q), ("n", n), ("seed", seed)) if v is not None and k not in takes]
    if unused:
        uses = ", ".join(f"--{k}" for k in takes) or "nothing (it is fixed)"
        raise ValidationError(f"--design {design} does not use {', '.join(f'--{k}' for k in unused)}: it takes {uses}")


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("dataset", help=COMMAND_HELP["dataset"])
    p.add_argument("--flight", choices=FLIGHT_MODELS, default="ballistic", help="flight model or executor (default: ballistic; mujoco: the simulated cell)")
    p.add_argument("--design", choices=DESIGNS, required=True, help="data-set design over the meta box")
    p.add_argument("--q", type=int, help="factorial: values per axis (q^3 tuples; per member with --member)")
    p.add_argument("--n", type=int, help="uniform: number of tuples (per member with --member)")
    p.add_argument("--seed", type=int, help="uniform/robot_test: random seed")
    p.add_argument("--out", required=True, help="output file, .csv or .parquet")
    p.add_argument("--jobs", type=int, default=1, help="worker processes for --flight mujoco or cell (default 1; "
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


def run(args: argparse.Namespace) -> int:
    from ..data.tables import TABLE_SUFFIXES, write_table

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
    refuse_unused_design_flags(args.design, q=args.q, n=args.n, seed=args.seed)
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
    failed = f", {meta['n_failed']} failed throw(s) dropped" if meta.get("n_failed") else ""
    noise = f" seed {meta['cell_seed']}" if "cell_seed" in meta else ""
    print(f"wrote {len(df)} throws of the paper's single typical throw ({args.design}, {executor.name}{noise}{failed}) "
          f"to {path}")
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
    refuse_unused_design_flags(args.design, q=args.q, n=args.n, seed=args.seed)
    require_design_args(args.design, q=args.q, n=args.n, seed=args.seed, per_member=True)
    if args.seed is not None:
        check_seed(args.seed, "--seed")
    check_file_output(args.out, "--out", "data table", suffixes=TABLE_SUFFIXES)
    df, meta = library_dataset(names, args.flight, args.design, q=args.q or 2, n=args.n, seed=args.seed or 0)
    path = write_table(df, args.out, meta)
    print(f"wrote {len(df)} throws of {len(names)} member(s) ({args.design}, {args.flight}) to {path}")
    return 0
