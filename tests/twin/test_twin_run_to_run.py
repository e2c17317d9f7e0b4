"""Run-to-run variation from physical causes: the disk's placement, the coil's temperature and the
hinges' creep carried from one run to the next (sensgrip.twin.simulate module notes, imperfection (e))."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sensgrip.backends.twin import TwinBackend
from sensgrip.devices.vcm import coil_temperature_step_unchecked, thermal_decay
from sensgrip.errors import InputError
from sensgrip.experiments import Grasp, Repeatability, run, split_runs
from sensgrip.twin.imperfections import Imperfections, draw_disk_placement
from sensgrip.twin.simulate import RunState, twin_disk
from sensgrip.units import MM

RATE = 200.0  # [Hz] enough for the quasi-static sine (0.3 rad/s) and the stage's 60 rad/s


@pytest.fixture(scope="module")
def backend():
    return TwinBackend()


@pytest.fixture(scope="module")
def series(backend):
    """Six runs of Experiment 2 on the 94 mm disk (III.A), seed 3."""
    protocol = Repeatability(grasp=Grasp(diameter=94 * MM, rate_hz=RATE), repetitions=6)
    return protocol, split_runs(run(protocol, backend, seed=3))


def test_placement_is_drawn_per_run_and_switches_off() -> None:
    backend = TwinBackend()
    profiles = Repeatability(grasp=Grasp(diameter=92 * MM, rate_hz=RATE), repetitions=3).profiles()
    disks = [twin_disk(p, backend.config, 5) for p in profiles]
    assert len({d.diameter for d in disks}) == 1  # one physical disk
    lateral = [d.centre_xy[1] for d in disks]
    assert len(set(lateral)) == 3 and all(d.centre_xy[0] == d.radius for d in disks)  # against the palm
    assert twin_disk(profiles[1], backend.config, 5) == disks[1]  # same seed, same placement
    off = TwinBackend(imperfections=Imperfections(disk_placement_std=0.0)).config
    assert twin_disk(profiles[1], off, 5).center is None


def test_placement_draw_is_validated() -> None:
    rng = np.random.default_rng(0)
    assert draw_disk_placement(0.0, rng) == 0.0
    with pytest.raises(InputError, match=r"std must be a non-negative finite number \[m\], got -1e-05"):
        draw_disk_placement(-1e-5, rng)
    with pytest.raises(InputError, match=r"disk_placement_std must be a finite number >= 0 and <= 0.001 \[m\]"):
        Imperfections(disk_placement_std=0.002)


def test_coil_temperature_is_carried_over_the_pause(backend, series) -> None:
    """Run r starts at the temperature run r-1 ended with, cooled over the 1 s pause with the last
    command (0.5 A) held: eq 7's exact step, to 1e-3 of the rise (the start is computed from the
    commanded set-point current, the log from the amplifier's real current: ~1 % gain scatter
    on I^2 over one pause is 1e-4 of the rise)."""
    protocol, runs = series
    vcm = backend.config.vcm
    for prev, run_ in zip(runs, runs[1:]):
        end = float(prev.ground_truth("true_temp_coil_c")[-1]) - backend.config.ambient_temperature_c
        i_hold = float(prev.channel("i_cmd_a")[-1])
        r = vcm.resistance * (1.0 + vcm.temperature_coefficient * end)
        expected = coil_temperature_step_unchecked(end, r * i_hold**2, vcm.thermal_resistance,
                                                   thermal_decay(protocol.pause, vcm))
        start = run_.ground_truth_metadata()["run_start"]["temperature_rise_k"]
        assert start == pytest.approx(expected, rel=1e-3)
        # the log records ambient + rise: equal to the last bits of a 20 degC sum
        assert float(run_.ground_truth("true_temp_coil_c")[0]) - backend.config.ambient_temperature_c == \
            pytest.approx(start, abs=1e-12)
    assert runs[0].ground_truth_metadata()["run_start"] == {"temperature_rise_k": 0.0, "creep_offset_m": 0.0}


def test_creep_is_carried_over_the_pause(backend, series) -> None:
    """Run r starts with the creep run r-1 left, relaxed over the pause towards beta X: within 3 %
    (the start is simulated from rested hinges; their 5 s memory fades by exp(-21 s / 5 s) = 1.5 %
    over the previous run, and that run's own placement differs)."""
    protocol, runs = series
    imp = backend.config.imperfections
    for prev, run_ in zip(runs, runs[1:]):
        s_end = float(prev.ground_truth("true_creep_m")[-1])
        x_end = float(prev.ground_truth("true_x_slider_m")[-1])
        target = imp.creep_fraction * x_end
        expected = target + (s_end - target) * math.exp(-protocol.pause / imp.creep_time_constant)
        start = run_.ground_truth_metadata()["run_start"]["creep_offset_m"]
        assert start == pytest.approx(expected, rel=0.03)
        assert float(run_.ground_truth("true_creep_m")[0]) == start


def test_the_spread_grows_at_the_proximal_contact(series) -> None:
    """III.A's shape: without contact the runs repeat to the encoder's counts; the placement spreads
    them once a finger touches ('small differences in the contact moment').  Spread = (max - min)/2
    over the runs at equal commanded current on the clamping branches; before the first true touch
    of any run <= 2 um (1 um counts, 0.2 um noise, the carried creep); after it at least 3x that."""
    _, runs = series
    n = min(r.n_samples for r in runs)
    x = np.array([r.channel("x_act_m")[:n] for r in runs])
    half = 0.5 * (x.max(axis=0) - x.min(axis=0))
    touching = np.any([(r.ground_truth("true_f_proximal_n")[:n] > 0) | (r.ground_truth("true_f_proximal_l_n")[:n] > 0)
                       for r in runs], axis=0)
    x_true = np.array([r.ground_truth("true_x_act_m")[:n] for r in runs])
    clamping = np.gradient(runs[0].channel("i_cmd_a")[:n]) > 0.0
    # the free closing path (X > 0, no run touching); on release the runs' creep already differs
    # with their grasps (the carried state of the same run), which is not III.A's "contact moment"
    free = ~touching & (x_true.max(axis=0) > 0.0) & clamping
    touching &= clamping
    assert free.sum() > 100 and touching.sum() > 100
    assert float(np.max(half[free])) <= 2.0e-6
    assert float(np.max(half[touching])) >= 3.0 * max(float(np.max(half[free])), 1e-6)


def test_a_repetition_needs_room_for_its_history(backend) -> None:
    profile = Grasp(diameter=92 * MM, rate_hz=RATE).profile(t0=1.0, repetition=2)
    with pytest.raises(InputError, match=r"repetition 2 starts at t0 = 1.0 s, before 2 runs of 20.95 s could have ended"):
        backend.execute(profile, seed=0)


def test_run_state_is_validated() -> None:
    with pytest.raises(InputError, match=r"RunState: temperature_rise must be a finite number >= 0"):
        RunState(temperature_rise=-1.0)
    with pytest.raises(InputError, match=r"RunState: creep_offset must be a finite number"):
        RunState(creep_offset=float("nan"))
