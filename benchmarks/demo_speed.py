"""Wall time of ``sensgrip demo`` (issue 9: full <= 120 s, goal <= 60 s; ``--quick`` <= 20 s on 2 cores).

Run::

    python benchmarks/demo_speed.py              # 3 runs of each, after one warm-up run
    python benchmarks/demo_speed.py --runs 5 --only quick

Each run is the whole command as a user types it (``sensgrip demo [--quick] --out DIR --force``,
a new process: imports, the twin, the estimators, the figures and the files included), timed
from outside; the CPU time is the operating system's accounting of the finished process and its
workers (``os.wait4``).  Prints the median, min and max and the load average before the runs:
on a shared machine a high load or a wide min-max says the figures are noisy.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

VARIANTS = {"full": [], "quick": ["--quick"]}
LIMITS_S = {"full": (120.0, 60.0), "quick": (20.0, 20.0)}  # (limit, goal) from issue 9


def _sensgrip() -> list[str]:
    exe = shutil.which("sensgrip")
    return [exe] if exe else [sys.executable, "-m", "sensgrip.cli.main"]


def time_once(args: list[str], out: Path) -> tuple[float, float, int]:
    """(wall [s], user + sys CPU of the process and its children [s], exit code) of one run."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([*_sensgrip(), "demo", *args, "--out", str(out), "--force"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    return wall, usage.ru_utime + usage.ru_stime, proc.returncode


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="counted runs of each variant (median quoted)")
    parser.add_argument("--warmup", type=int, default=1, help="runs not counted, first")
    parser.add_argument("--only", choices=sorted(VARIANTS), action="append", help="variant(s) to time")
    args = parser.parse_args(argv)
    variants = args.only or list(VARIANTS)
    load = os.getloadavg()
    print(f"# sensgrip demo wall time: {os.cpu_count()} cores, load average {load[0]:.2f} / {load[1]:.2f} / "
          f"{load[2]:.2f} before the runs; {args.runs} counted runs after {args.warmup} warm-up\n")
    print("| variant | wall median [s] | wall min - max [s] | CPU median [s] | limit / goal [s] | within limit |")
    print("|---|---|---|---|---|---|")
    failed = False
    with tempfile.TemporaryDirectory(prefix="demo-speed-") as tmp:
        for name in variants:
            out = Path(tmp) / name
            walls, cpus = [], []
            for k in range(args.warmup + args.runs):
                wall, cpu, code = time_once(VARIANTS[name], out)
                if code != 0:
                    print(f"sensgrip demo {' '.join(VARIANTS[name])} exited with {code}", file=sys.stderr)
                    failed = True
                    break
                if k >= args.warmup:
                    walls.append(wall)
                    cpus.append(cpu)
            if not walls:
                continue
            limit, goal = LIMITS_S[name]
            med = statistics.median(walls)
            print(f"| {name} | {med:.1f} | {min(walls):.1f} - {max(walls):.1f} | {statistics.median(cpus):.1f} | "
                  f"{limit:g} / {goal:g} | {'yes' if med <= limit else 'no'} |")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
