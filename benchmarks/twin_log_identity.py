"""Do two versions of the twin write the same logs?  A before/after check for speed work.

Run the reference version first, then the changed one::

    git stash / git checkout <before>;  python benchmarks/twin_log_identity.py --write /tmp/twin_ref.npz
    git checkout <after>;               python benchmarks/twin_log_identity.py --check /tmp/twin_ref.npz

The experiments (each with a fresh :class:`~sensgrip.backends.twin.TwinBackend`, seed 3):
grasps of 88, 92 and 95 mm, Experiment 1 (calibration, the bare stage), a 3-run
repeatability series on 94 mm (the run-to-run state), and a 92 mm grasp on a softer compliant
disk (1e4 N/m instead of the default 3e4 N/m).  ``--check`` compares every channel (measured
and ``true_*``) and the time base sample for sample, and the metadata (truth included, the
software versions left out) as text and prints, per experiment, whether the
logs are bitwise identical, else the largest difference per channel and whether it is
round-off (:data:`ROUND_OFF` of the channel's largest magnitude); the exit code is 0 if every
log is bitwise identical or equal to round-off.  The reference file is not committed: it holds
the arrays of the machine it was made on (a different numpy or BLAS may round differently).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from sensgrip.backends.twin import TwinBackend
from sensgrip.experiments import Calibration, Grasp, Repeatability, run
from sensgrip.twin.imperfections import Imperfections
from sensgrip.units import MM

SEED = 3
#: largest difference, relative to the channel's largest magnitude, that counts as round-off:
#: the load table's rows are Newton solutions, and two Newton paths to the same row agree to
#: ~1e-13 relative (the KKT solve's conditioning; mechanics/continuation.py NODE_MAX_ITER), which
#: reaches the logs as up to 1.5e-12 of a channel's largest value (92 mm: the distal contact
#: force); 1e-11 leaves a margin of ~7 and is 1e7 times below one encoder count (1 um) in ~5 mm
ROUND_OFF = 1e-11


def experiments() -> dict[str, object]:
    """name -> log of each experiment of the module docstring."""
    logs = {}
    for d_mm in (88, 92, 95):
        logs[f"grasp_{d_mm}mm"] = run(Grasp(diameter=d_mm * MM), TwinBackend(), seed=SEED)
    logs["calibration"] = run(Calibration(), TwinBackend(), seed=SEED)
    logs["repeatability_3x94mm"] = run(Repeatability(grasp=Grasp(diameter=94 * MM), repetitions=3), TwinBackend(),
                                       seed=SEED)
    soft = TwinBackend(imperfections=Imperfections(disk_stiffness=1.0e4))
    logs["grasp_92mm_soft_disk"] = run(Grasp(diameter=92 * MM), soft, seed=SEED)
    return logs


def arrays(logs: dict[str, object]) -> dict[str, np.ndarray]:
    """'experiment/channel' -> samples (and 'experiment/t_s' the time base, 'experiment/metadata'
    the metadata with its truth entry as JSON text, the software versions left out)."""
    out = {}
    for name, log in logs.items():
        out[f"{name}/t_s"] = np.asarray(log.time)
        meta = {k: v for k, v in log.metadata.items() if k != "versions"}
        meta["truth"] = log.ground_truth_metadata()
        out[f"{name}/metadata"] = np.array(json.dumps(meta, sort_keys=True, default=repr))
        for ch in log.measured_names:
            out[f"{name}/{ch}"] = np.asarray(log.channel(ch))
        for ch in log.ground_truth_names:
            out[f"{name}/{ch}"] = np.asarray(log.ground_truth(ch))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", metavar="FILE", help="write the logs of this version to FILE (.npz)")
    group.add_argument("--check", metavar="FILE", help="compare the logs of this version with FILE")
    args = parser.parse_args(argv)
    now = arrays(experiments())
    if args.write:
        np.savez_compressed(args.write, **now)
        print(f"wrote {len(now)} arrays to {args.write}")
        return 0
    with np.load(args.check) as ref_file:
        ref = {k: ref_file[k] for k in ref_file.files}
    if set(ref) != set(now):
        print(f"channels differ: only in the reference {sorted(set(ref) - set(now))}, "
              f"only now {sorted(set(now) - set(ref))}")
        return 1
    worst_verdict = 0  # 0 bitwise, 1 round-off, 2 differs
    for exp in sorted({k.split("/")[0] for k in now}):
        keys = sorted(k for k in now if k.startswith(exp + "/"))
        notes, verdict = [], 0
        for k in keys:
            a, b = ref[k], now[k]
            if a.shape != b.shape or a.dtype.kind != b.dtype.kind:
                notes.append(f"{k}: shape {a.shape} -> {b.shape}")
                verdict = 2
            elif a.dtype.kind == "U":
                if a != b:
                    notes.append(f"{k}: differs")
                    verdict = 2
            elif not np.array_equal(a, b):
                diff = float(np.max(np.abs(a - b)))
                rel = diff / max(float(np.max(np.abs(a))), 1e-300)
                within = rel <= ROUND_OFF
                notes.append(f"{k}: max |diff| {diff:.3g} ({rel:.2g} of its largest value"
                             f"{', round-off' if within else ''})")
                verdict = max(verdict, 1 if within else 2)
        worst_verdict = max(worst_verdict, verdict)
        n = now[f"{exp}/t_s"].size
        word = ("bitwise identical", f"equal to round-off (<= {ROUND_OFF:g} relative)", "DIFFERS")[verdict]
        print(f"{exp:24s} {n:7d} samples x {len(keys)} arrays: {word}")
        for note in notes:
            print("    " + note)
    return 0 if worst_verdict < 2 else 1


if __name__ == "__main__":
    sys.exit(main())
