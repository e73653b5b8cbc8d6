"""``dmpmanifold dataset``: simulate a data set of throws and write it as CSV or Parquet."""

from __future__ import annotations

import argparse

from ..data.designs import DESIGNS
from ..task.flight import THROW_MODELS as FLIGHT_MODELS


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("dataset", help="simulate a task/meta data set (factorial, uniform or robot design)")
    p.add_argument("--flight", choices=FLIGHT_MODELS, default="ballistic", help="flight model (default: ballistic)")
    p.add_argument("--design", choices=DESIGNS, required=True, help="data-set design over the meta box")
    p.add_argument("--q", type=int, help="factorial: values per axis (q^3 tuples)")
    p.add_argument("--n", type=int, help="uniform: number of tuples")
    p.add_argument("--seed", type=int, help="uniform/robot_test: random seed")
    p.add_argument("--out", required=True, help="output file, .csv or .parquet")
    p.add_argument("--jobs", type=int, default=1, help="worker processes for --flight mujoco (default 1)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from ..data.dataset import simulate_dataset
    from ..data.tables import write_table

    df, meta = simulate_dataset(args.design, flight=args.flight, q=args.q, n=args.n, seed=args.seed, n_jobs=args.jobs)
    path = write_table(df, args.out, meta)
    print(f"wrote {len(df)} throws ({args.design}, {args.flight}) to {path}")
    return 0
