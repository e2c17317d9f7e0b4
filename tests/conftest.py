"""Settings for the whole test session (loaded before any test module imports numpy).

One BLAS thread per process.  The suite runs on a 2-core machine as 2 xdist workers (``-n auto``),
and many of its tests solve small linear systems (the kriging calibration, the gain-error fits,
the relaxation fits): with OpenBLAS's default of one thread per core, each worker's threads
contend with the other worker's for the same two cores, and those calls ran 2-4x slower than on
one thread (tests/estimation/test_gain_error.py alone: 43 s -> 12 s of CPU on this machine, same
results).  The parallelism is the workers'; a library's own threads only oversubscribe it.  The
variables are read when numpy loads OpenBLAS, so they are set here, before any test module
imports it; the CLI subprocesses the tests start inherit them.  ``setdefault``: a value set in the
environment (a developer measuring threaded BLAS) still wins.
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")


# -- scheduling: the heaviest modules first ----------------------------------------------------------
#
# ``--dist loadscope`` sends whole modules to the workers, one at a time as each finishes; xdist's
# default queue puts the modules with the most tests first, so a module of few but long tests (the
# demo's six, ~15 % of one worker's time) comes near the end, where it can still be running on one
# worker after the other has finished (the wall time is then that module's tail; not measured
# here, the machine's load was too noisy for it).  Longest first (LPT) lets the short
# modules fill in at the end instead.  The list is the modules above ~12 s (2026-12-17, one BLAS
# thread, ``pytest -n 2 --dist loadscope --durations=0`` summed per module), heaviest first; a
# module not in it keeps xdist's order after them (most tests first).  A renamed or new module is
# merely not moved forward: the list only orders, it never selects or skips a test.
HEAVY_MODULES_FIRST = (
    "tests/report/test_demo.py",
    "tests/estimation/test_analyze.py",
    "tests/online/test_emulator.py",
    "tests/estimation/test_log_clock.py",
    "tests/online/test_modbus_server.py",
    "tests/online/test_cli_serve.py",
    "tests/online/test_monitor.py",
    "tests/cli/test_cli_estimate.py",
    "tests/mechanics/test_mech_random_linkages.py",
    "tests/mechanics/test_mech_lift_off_lock.py",
    "tests/estimation/test_session.py",
    "tests/twin/test_twin_run_to_run.py",
    "tests/estimation/test_gain_error.py",
    "tests/estimation/test_size_full_contact.py",
    "tests/estimation/test_offset_choice.py",
    "tests/studies/test_studies_resume.py",
    "tests/estimation/test_analyze_design_reference.py",
    "tests/studies/test_studies_engine.py",
    "tests/online/test_monitor_refine.py",
    "tests/estimation/test_stage_delay.py",
    "tests/io/test_io_atomic.py",
    "tests/experiments/test_experiments_runner.py",
    "tests/online/test_slip.py",
    "tests/estimation/test_encoder_freeze.py",
)


def pytest_configure(config) -> None:
    # xdist's own reordering (most tests first) would undo the order below; it is applied in the
    # controller, which reads this option (xdist >= 3.6 has it; earlier ones keep the collection order)
    if getattr(config.option, "dist", "no") == "loadscope" and hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False


def pytest_collection_modifyitems(session, config, items) -> None:
    """Heaviest modules first (:data:`HEAVY_MODULES_FIRST`), then the rest by their number of tests;
    each module's tests keep their order.  Only in an xdist worker (the order is the scheduler's
    queue there); a plain ``pytest`` run keeps the usual file order."""
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return
    rank = {name: i for i, name in enumerate(HEAVY_MODULES_FIRST)}
    modules: dict[str, list] = {}
    for item in items:
        modules.setdefault(item.nodeid.split("::", 1)[0], []).append(item)
    order = sorted(modules, key=lambda m: (rank.get(m, len(rank)), -len(modules[m])))
    items[:] = [item for m in order for item in modules[m]]
