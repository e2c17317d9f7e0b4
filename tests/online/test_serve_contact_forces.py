"""The contact-force registers across the grasps of one serve session (user report F3).

The emulator solved the contact forces when the hold began and again only when F^ moved by 0.08 N.
At rFR = 255 (3 N) on the 92 mm disk the full contact is confirmed up to ~2 s after the hold began,
at a steady F^, so from the second grasp of a session on the registers kept the half-contact law's
solve under full-contact flags: proximal 1.23 +- 0.01 N, distal 0 +- 0 (the twin: proximal
0.65 / 0.78 N, distal 0.99 / 0 N on the right / left finger).  Rig: the conftest's (seed 3).
"""

from __future__ import annotations

import pytest

from sensgrip.online.robotiq import Obj

#: how far the one-finger registers may lie outside the twin's two fingers' range [N]: the online
#: estimate is the symmetric model's finger (estimation.contact_forces: each finger F^ / 2), and the
#: twin's left finger is rotated (it touches later and carries less); 0.15 N is that asymmetry's
#: size on the proximal force (0.65 vs 0.78 N at 3 N)
FINGER_SPREAD = 0.15


@pytest.fixture
def rig_92(make_rig):
    return make_rig(diameter_mm=92.0)


def test_contact_forces_follow_the_pose_on_every_grasp_of_a_session(rig_92):
    rig = rig_92
    rig.activate()
    for k in range(4):
        rig.write(act=1, gto=1, position=255, speed=255, force=255)
        assert rig.run(8.0, until=lambda s: s["obj"] != Obj.MOVING), k
        assert rig.status()["obj"] == Obj.CONTACT_CLOSING, k
        rig.run(3.5)  # regulate, hold; the full contact is confirmed within it
        flags = int(rig.extra("flags"))
        pose = (flags >> 1) & 3
        prox, dist = rig.extra("f_proximal_mn", 1e-3), rig.extra("f_distal_mn", 1e-3)
        # the registers are the monitor's solve at the present pose (to the 1 mN count and what F^
        # moved since the solve, within force_resolve = 0.08 N)
        fresh = rig.emu.monitor.contact_forces()
        assert fresh is not None
        assert abs(prox - fresh["proximal"]) < 0.08 and abs(dist - fresh["distal"]) < 0.08, (k, prox, dist, fresh)
        log = rig.plant.log()
        i = rig.emu.samples - 1
        p_true = [log.ground_truth(n)[i] for n in ("true_f_proximal_n", "true_f_proximal_l_n")]
        d_true = [log.ground_truth(n)[i] for n in ("true_f_distal_n", "true_f_distal_l_n")]
        assert min(p_true) - FINGER_SPREAD <= prox <= max(p_true) + FINGER_SPREAD, (k, prox, p_true)
        if pose == 2:  # full contact: a distal force, as the twin's leading finger carries
            assert max(d_true) > 0.5 and dist > 0.3, (k, dist, d_true)
        rig.write(act=1, gto=1, position=0, speed=255, force=255)
        assert rig.run(8.0, until=lambda s: s["obj"] != Obj.MOVING), k
        rig.run(0.5)

