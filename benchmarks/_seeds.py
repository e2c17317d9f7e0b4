"""The per-rig pool the seed benchmarks share: ``--seeds`` rigs, ``--workers`` processes, one list of rows."""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
from collections.abc import Callable
from typing import Any


def rows_over_seeds(doc: str, per_seed: Callable[[int], list[Any]],
                    argv: list[str] | None = None) -> tuple[argparse.Namespace, list[Any]]:
    """Parse ``--seeds`` (default 20) and ``--workers`` (default 2 or the cores), run ``per_seed`` on
    seeds 0 .. n-1 in a fork pool, and return the arguments and every seed's rows in seed order."""
    ap = argparse.ArgumentParser(description=doc.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=20, help="rigs (default 20)")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args(argv)
    with mp.get_context("fork").Pool(args.workers) as pool:
        rows = [r for rs in pool.map(per_seed, range(args.seeds)) for r in rs]
    return args, rows
