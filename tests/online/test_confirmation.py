"""The one schedule of the monitor's onset search (sensgrip.online.confirmation.EnvelopeSchedule)."""

from __future__ import annotations

from sensgrip.online.confirmation import EnvelopeSchedule, OnsetConfirmation


def test_an_attempt_is_due_lag_samples_after_the_envelope_reaches_the_level():
    """Level 1.0, step 0.5, lag 3: the envelope reaching 1.2 at sample 10 makes sample 13 due, once; the
    next attempt is scheduled when the envelope reaches 1.7 (the level carried from where it was reached),
    and not while one is due."""
    s = EnvelopeSchedule(0.5)
    s.level = 1.0
    s.schedule(0.9, 9, 3)
    assert s.due == -1  # below the level
    s.schedule(1.2, 10, 3)
    assert (s.due, s.level) == (13, 1.7)
    s.schedule(5.0, 11, 3)  # an attempt is due: nothing new is scheduled
    assert (s.due, s.level) == (13, 1.7)
    assert not s.take(12)
    assert s.take(13) and not s.take(14)  # taken once
    s.schedule(1.6, 15, 3)
    assert s.due == -1
    s.schedule(1.7, 16, 3)
    assert s.due == 19


def test_the_search_state_round_trips():
    """state() / from_state(): every field, the two schedules' levels and dues included."""
    c = OnsetConfirmation()
    c.trigger, c.attempts, c.refining, c.ref_branch, c.ref_env = 1e-3, 4, True, 120, 2.5e-3
    c.confirm_at.level, c.confirm_at.due, c.refine_at.level, c.refine_at.due = 1.2e-3, 77, 1.5e-3, -1
    d = OnsetConfirmation.from_state(c.state())
    assert d.state() == c.state()
    assert d.confirm_at.step == c.confirm_at.step and d.refine_at.step == c.refine_at.step
