"""``sensgrip demo`` and ``sensgrip report``: the thesis's programme on the twin as a report folder.

Thin: parse, call :mod:`sensgrip.demo`, show progress on stderr (a bar on a terminal, one line
per step otherwise) and print the result table on stdout at the end.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

import click

__all__ = ["demo", "report", "StderrProgress"]


class StderrProgress:
    """Progress on a stream: a redrawn bar on a TTY, plain ``[k/n] label`` lines otherwise."""

    def __init__(self, stream: TextIO | None = None, *, width: int = 28) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.width = width
        self.t0 = time.perf_counter()

    def __call__(self, done: int, total: int, label: str) -> None:
        elapsed = time.perf_counter() - self.t0
        if self.tty:
            filled = int(self.width * done / max(total, 1))
            bar = "#" * filled + "-" * (self.width - filled)
            end = "\n" if done >= total else ""
            self.stream.write(f"\r[{bar}] {done}/{total} {elapsed:5.1f} s  {label[:40]:40}{end}")
        else:
            self.stream.write(f"[{done}/{total}] {elapsed:.1f} s {label}\n")
        self.stream.flush()


@click.command("demo")
@click.option("--out", "out", type=click.Path(file_okay=True, dir_okay=True), default="sensgrip-demo",
              show_default=True, help="Folder to write (must be absent or empty unless --force).")
@click.option("--quick", is_flag=True,
              help="Three disks, four repetitions, a shorter chirp: about 60 % of the full run's time "
                   "(benchmarks/demo_speed.py).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Seed of the twin.")
@click.option("--force", is_flag=True, help="Replace the contents of a non-empty --out.")
@click.option("--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes for the experiments (default: the cores).")
def demo(out: str, quick: bool, seed: int, force: bool, jobs: int | None) -> None:
    """Run the thesis's experiments on the digital twin and write a self-contained HTML report.

    Writes OUT/report.html, OUT/results.json (every number), OUT/calibration.toml, OUT/size.toml
    and the logs OUT/logs/*.csv; prints the result table at the end.
    """
    from sensgrip.demo import DemoSettings, run_demo
    from sensgrip.demo.render import format_text_table

    result = run_demo(out, DemoSettings(quick=quick, seed=seed), force=force, jobs=jobs, progress=StderrProgress())
    click.echo(format_text_table(result.analysis.rows))
    click.echo(f"\nreport: {result.directory / 'report.html'}  ({result.timings['total']:.1f} s)")


@click.command("report")
@click.argument("directory", type=click.Path(file_okay=False, dir_okay=True))
def report(directory: str) -> None:
    """Rebuild DIRECTORY/report.html from the folder's logs and results.json (no twin run)."""
    from sensgrip.demo import read_results, regenerate_report
    from sensgrip.demo.render import format_text_table
    from sensgrip.demo.results import ResultRow

    done = regenerate_report(directory, progress=StderrProgress())
    rows = [ResultRow.from_dict(r) for r in read_results(done.path.parent / "results.json")["rows"]]
    click.echo(format_text_table(rows))
    if done.differing:
        click.echo(f"warning: the logs no longer give the numbers of results.json for {len(done.differing)} rows "
                   f"({', '.join(done.differing[:5])}{', ...' if len(done.differing) > 5 else ''}); "
                   "the tables show results.json", err=True)
    click.echo(f"\nreport: {done.path}")
