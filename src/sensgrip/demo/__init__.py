"""sensgrip.demo: the thesis's whole programme on the digital twin, as a report a person reads.

``sensgrip demo`` runs every experiment of the thesis on :class:`~sensgrip.backends.twin.TwinBackend`,
estimates everything from the measured channels, and writes a folder: ``report.html`` (self-contained),
``results.json`` (every number), ``calibration.toml``, ``size.toml`` and the CSV logs.
``sensgrip report DIR`` rebuilds the page from that folder without running the twin.

Three modules, one job each: :mod:`~sensgrip.demo.results` computes the numbers from the logs,
:mod:`~sensgrip.demo.render` draws the figures and renders the page (through
:mod:`sensgrip.report.html` and :mod:`sensgrip.plots`), :mod:`~sensgrip.demo.run` runs the
experiments and writes the folder.  The package sits above ``plots`` and ``report`` (it uses
both) and below ``cli``.
"""

from __future__ import annotations

from sensgrip.demo.results import DemoAnalysis, DemoSettings, ResultRow, analyse_logs, demo_protocols
from sensgrip.demo.run import DemoOutput, read_demo_logs, read_results, regenerate_report, run_demo

__all__ = [
    "DemoAnalysis",
    "DemoOutput",
    "DemoSettings",
    "ResultRow",
    "analyse_logs",
    "demo_protocols",
    "read_demo_logs",
    "read_results",
    "regenerate_report",
    "run_demo",
]
