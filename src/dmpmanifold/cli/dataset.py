"""``dmpmanifold dataset``: simulate a data set of throws and write it as CSV or Parquet.

``--flight`` names the throw executor (:func:`~dmpmanifold.tasks.throw.executors.executor_for`),
``--jobs`` is its number of worker processes; its name goes into the file's metadata.
"""

from __future__ import annotations

import argparse

from ..tasks.throw.designs import DESIGNS, MAX_DESIGN_TUPLES, factorial_size
from ..errors import ValidationError
from ..tasks.throw.flight import THROW_MODELS as FLIGHT_MODELS
from ._common import check_jobs


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("dataset", help="simulate a task/meta data set (factorial, uniform or robot design)")
    p.add_argument("--flight", choices=FLIGHT_MODELS, default="ballistic", help="flight model or executor (default: ballistic; mujoco: the simulated cell)")
    p.add_argument("--design", choices=DESIGNS, required=True, help="data-set design over the meta box")
    p.add_argument("--q", type=int, help="factorial: values per axis (q^3 tuples)")
    p.add_argument("--n", type=int, help="uniform: number of tuples")
    p.add_argument("--seed", type=int, help="uniform/robot_test: random seed")
    p.add_argument("--out", required=True, help="output file, .csv or .parquet")
    p.add_argument("--jobs", type=int, default=1, help="worker processes for --flight mujoco (default 1)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from ..tasks.throw.dataset import simulate_dataset
    from ..tasks.throw.executors import executor_for
    from ..data.tables import TABLE_SUFFIXES, write_table
    from ..persistence import check_output_file

    check_jobs(args.jobs)
    # refuse a bad size or output path before minutes of simulation, not after
    if args.design == "factorial" and args.q is not None:
        factorial_size(args.q)
    if args.design == "uniform" and args.n is not None and args.n > MAX_DESIGN_TUPLES:
        raise ValidationError(f"--n {args.n:,} is above the limit of {MAX_DESIGN_TUPLES:,} tuples")
    check_output_file(args.out, "--out", suffixes=TABLE_SUFFIXES)

    executor = executor_for(args.flight, n_jobs=args.jobs)
    df, meta = simulate_dataset(args.design, q=args.q, n=args.n, seed=args.seed, executor=executor)
    path = write_table(df, args.out, meta)
    failed = f", {meta['n_failed']} failed throw(s) dropped" if meta.get("n_failed") else ""
    print(f"wrote {len(df)} throws ({args.design}, {executor.name}{failed}) to {path}")
    return 0
