"""What the mechanics say to a user who brings a design of their own (user walkthrough 3).

A design that solves but contradicts sensgrip's conventions must be refused with a message
that names the key to fix; a summary of a sweep must agree with its rows and events.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sensgrip.design.loader import load_design
from sensgrip.errors import DesignError
from sensgrip.mechanics.sweep import GripperModel, _graspable_note


def _reversed(name: str = "nylon"):
    design = load_design(name)
    u = design.slider.direction
    return dataclasses.replace(design, slider=dataclasses.replace(design.slider, direction=(-u[0], -u[1])))


def test_a_reversed_slider_direction_is_refused_naming_the_key():
    """The nylon preset with direction [1, 0] opens as X grows (H5 moves out at ~1 mm per mm):
    refused when compiled, with the key, the value and the fix, never a graspable range."""
    with pytest.raises(DesignError, match=r"design 'nylon': X > 0 opens this gripper: with \[slider\] direction = "
                                          r"\[1, 0\] the proximal phalanx moves its point 'H5' away from the centre "
                                          r"line .*reverse it \(\[slider\] direction = \[-1, 0\]\)") as info:
        GripperModel(_reversed())
    assert "must be" not in str(info.value)  # no "a centred disk ... must be a to b mm"


@pytest.mark.parametrize("name", ["nylon", "steel"])
def test_the_presets_close(name):
    """The shipped presets close as X grows: they compile (the check does not refuse them)."""
    GripperModel(load_design(name))


def test_the_graspable_note_never_gives_an_inverted_range():
    """A gripper more open at the end of its stroke than at X = 0 (it closes, then opens again)
    has no graspable range: the note says so instead of 'must be 129.0 to 106.2 mm'."""
    model = GripperModel(load_design("nylon"))
    model._graspable = (0.129, 0.1062)  # the cached range of such a gripper [m]
    note = _graspable_note(model)
    assert "must be" not in note and "more open than at X = 0" in note
    model._graspable = (0.0804, 0.0965)
    assert _graspable_note(model) == " (a centred disk touching the palm must be 80.4 to 96.5 mm)"
    assert np.isfinite(model._graspable).all()


def test_unshown_events_are_those_no_row_shows():
    """94 mm, rigid: touch at 1.137 mm, lock at 3.678 mm.  On 401 rows to 8 mm (20 um apart) every event has a
    row after it; on rows 0, 4, 8 mm with the sweep stopped at the lock (no f_max) neither the touch nor the lock
    has a row; with f_max the locked rows show the lock, the touch still has none."""
    from sensgrip.mechanics.contact import Disk
    from sensgrip.mechanics.report import unshown_events
    from sensgrip.units import MM

    model = GripperModel(load_design("nylon"))
    disk = Disk(94 * MM)
    assert unshown_events(model.sweep(np.linspace(0, 8 * MM, 401), disk, f_max=4.0)) == []
    coarse = np.linspace(0, 8 * MM, 3)
    kinds = [(e.kind.value, str(e.contact)) for e in unshown_events(model.sweep(coarse, disk)) if e.finger == "r"]
    assert kinds == [("touch", "proximal"), ("touch", "distal"), ("lock", "all")]
    kinds = [(e.kind.value, str(e.contact)) for e in unshown_events(model.sweep(coarse, disk, f_max=4.0))
             if e.finger == "r"]
    assert kinds == [("touch", "proximal")]


def test_a_compliant_sweep_past_a_toggle_keeps_its_rows_with_keep_partial():
    """Nylon on a 94 mm disk of 3e4 N/m: the linkage toggles beyond X = 4.676 mm.  Without keep_partial
    the sweep raises (unchanged); with it, the rows up to the toggle are kept, to within one grid row
    (0.1 mm), equal to the rows a sweep stopped short of the toggle gives, and ``stopped`` names X."""
    from sensgrip.errors import LinkageClosureError
    from sensgrip.mechanics.contact import Disk
    from sensgrip.units import MM

    model = GripperModel(load_design("nylon"))
    disk = Disk(94 * MM, stiffness=3e4)
    x = np.linspace(0, 10 * MM, 101)
    with pytest.raises(LinkageClosureError, match=r"cannot follow the slider beyond X = 4\.67588 mm") as err:
        model.sweep(x, disk)
    # the error says how far the branch went (the message's X, to its 6 digits), which keep_partial solves up to
    assert err.value.x_reached == pytest.approx(4.67588 * MM, abs=0.5e-5 * MM)
    part = model.sweep(x, disk, keep_partial=True)
    assert 4.676 * MM - 0.1 * MM < part.x[-1] < 4.676 * MM  # the last grid row before the toggle
    assert part.stopped == str(err.value)  # the failure itself, not a later attempt's
    short = model.sweep(x[:part.n], disk)
    assert short.stopped == ""
    # the same equilibria (both solved from the same start on the same rows): round-off of Newton
    np.testing.assert_allclose(part.force, short.force, rtol=1e-9, atol=1e-12)
