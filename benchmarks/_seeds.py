"""The per-rig pool the seed benchmarks share: ``--seeds`` rigs, ``--workers`` processes, one list of rows."""

from __future__ import annotations

import argparse
import functools
import multiprocessing as mp
import os
from collections.abc import Callable
from typing import Any


def rows_over_seeds(doc: str, per_seed: Callable[..., list[Any]], argv: list[str] | None = None,
                    extra: Callable[[argparse.ArgumentParser], None] | None = None
                    ) -> tuple[argparse.Namespace, list[Any]]:
    """Parse ``--seeds`` (default 20), ``--first-seed`` (default 0) and ``--workers`` (default 2 or the
    cores), run ``per_seed`` on seeds first .. first + n - 1 in a fork pool, and return the arguments
    and every seed's rows in seed order (``args.seed_range`` holds the seeds).  ``extra`` adds a
    benchmark's own arguments; ``per_seed`` is then called as ``per_seed(seed, args)``."""
    ap = argparse.ArgumentParser(description=doc.split("\n")[0])
    if extra is not None:
        extra(ap)
    ap.add_argument("--seeds", type=int, default=20, help="rigs (default 20)")
    ap.add_argument("--first-seed", type=int, default=0, help="first rig's seed (default 0; 20: other rigs)")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args(argv)
    if args.seeds < 1 or args.first_seed < 0:
        ap.error(f"--seeds must be >= 1 and --first-seed >= 0, got {args.seeds} and {args.first_seed}")
    args.seed_range = range(args.first_seed, args.first_seed + args.seeds)
    with mp.get_context("fork").Pool(args.workers) as pool:
        task = per_seed if extra is None else functools.partial(_with_args, per_seed, args)
        rows = [r for rs in pool.map(task, args.seed_range, chunksize=1) for r in rs]
    return args, rows


def _with_args(per_seed: Callable[..., list[Any]], args: argparse.Namespace, seed: int) -> list[Any]:
    return per_seed(seed, args)
