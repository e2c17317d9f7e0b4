"""The Robotiq 2F-85 register map: encoding against the manual's own frames, validation of writes."""

from __future__ import annotations

import pytest

from sensgrip.errors import InputError
from sensgrip.online.robotiq import (
    EXTRAS,
    MISSING,
    Obj,
    RobotiqRequest,
    RobotiqScale,
    RobotiqStatus,
    decode_request,
    encode_extras,
    encode_request,
    encode_status,
    from_int16,
    to_int16,
)

EMPTY = [0] * 8


def test_status_matches_the_manuals_example_frames():
    """Manual 4.7 step 8/5 responses: F9 00 00 00 0D 00 (open done) and B9 00 00 FF BD 00 (grip done)."""
    opened = RobotiqStatus(act=1, gto=1, sta=3, obj=Obj.AT_POSITION, position_request=0, position=0x0D)
    assert encode_status(opened)[:3] == [0xF900, 0x0000, 0x0D00]
    gripped = RobotiqStatus(act=1, gto=1, sta=3, obj=Obj.CONTACT_CLOSING, position_request=0xFF, position=0xBD)
    assert encode_status(gripped)[:3] == [0xB900, 0x00FF, 0xBD00]
    moving = RobotiqStatus(act=1, gto=1, sta=3, obj=Obj.MOVING, position=0xBB, current=0x10)
    assert encode_status(moving)[:3] == [0x3900, 0x0000, 0xBB10]


def test_request_round_trip_and_the_clients_words():
    """pyrobotiqgripper writes 0x0900 for rACT + rGTO, then [rPR, rSP << 8 | rFR] at 1001."""
    req, image = decode_request(1000, [0x0900, 255, (150 << 8) | 100], EMPTY)
    assert req == RobotiqRequest(act=1, gto=1, position=255, speed=150, force=100)
    assert encode_request(req) == image[:3]
    # a partial write keeps the other registers of the image
    req2, _ = decode_request(1001, [7], image)
    assert (req2.act, req2.gto, req2.position, req2.speed, req2.force) == (1, 1, 7, 150, 100)


@pytest.mark.parametrize(("address", "values", "match"), [
    (1000, [0x0940, 0, 0], r"register 1000 = 0x0940 sets reserved bits"),
    (1000, [0x0901, 0, 0], r"register 1000 = 0x0901 sets reserved bits"),
    (1001, [0x0100], r"register 1001 = 0x0100: its high byte is reserved"),
    (1003, [1], r"register 1003 = 0x0001 is reserved and must be 0"),
    (999, [0, 0], r"registers 999..1000 are outside the robot output registers 1000..1007"),
    (1006, [0, 0, 0], r"registers 1006..1008 are outside"),
    (1000, [70000], r"register 1000 must be a 16-bit word \(0 .. 65535\), got 70000"),
    (1000, [], r"needs at least one register"),
])
def test_bad_writes_name_register_and_value(address, values, match):
    with pytest.raises(InputError, match=match):
        decode_request(address, values, EMPTY)


def test_int16_words_and_missing_values():
    assert to_int16(-1e-6, 1e-6) == 0xFFFF  # two's complement
    assert from_int16(0xFFFF, 1e-6) == pytest.approx(-1e-6, rel=1e-12)
    assert to_int16(None, 1.0) == MISSING & 0xFFFF
    assert to_int16(float("nan"), 1.0) == MISSING & 0xFFFF
    assert to_int16(1e9, 1.0) == MISSING & 0xFFFF  # out of range is missing, never wrapped or clamped
    assert from_int16(MISSING & 0xFFFF, 1.0) is None
    words = encode_extras({"diameter": 0.09214, "force": 2.0, "current": -0.5})
    assert len(words) == len(EXTRAS)
    assert from_int16(words[6], 1e-5) == pytest.approx(0.09214, abs=5e-6)  # half a count of 10 um
    assert from_int16(words[12], 1e-3) == pytest.approx(-0.5, abs=5e-4)


def test_scale_maps_bytes_to_si_and_back():
    sc = RobotiqScale(stroke=10e-3)
    assert sc.position_of(0, -2.8e-3) == pytest.approx(-2.8e-3, abs=1e-15)
    assert sc.position_of(255, -2.8e-3) == pytest.approx(7.2e-3, abs=1e-15)
    assert sc.byte_of(sc.position_of(137, -2.8e-3), -2.8e-3) == 137
    assert sc.byte_of(20e-3, 0.0) == 255  # the byte saturates; the extras carry X itself
    assert sc.speed_of(255) == pytest.approx(sc.v_max, rel=1e-12)
    assert sc.force_of(0) == pytest.approx(sc.f_min, rel=1e-12)
    with pytest.raises(InputError, match=r"RobotiqScale: f_max must be a finite number >= 3"):
        RobotiqScale(stroke=10e-3, f_min=3.0, f_max=2.0)
    with pytest.raises(InputError, match=r"RobotiqRequest: position must be"):
        RobotiqRequest(position=256)
