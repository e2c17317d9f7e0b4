"""Gripping pose from F^ and X: no / half / full contact, transition regions and contact onsets (III.D-E).

Both methods work on one **path** at a time: all samples of the clamping branches (X
increasing), or all samples of the releasing branches (X decreasing), pooled and read as a
function of X.  The two paths are kept apart because they differ by hysteresis (III.H).  Along a
path the pose can only change in the order no -> half -> full contact with increasing X (the
fingers close monotonically with the slider), so the pose of a sample follows from where its X
lies relative to the path's onsets.  That is how both methods avoid the two traps of a level
test applied sample by sample:

* the half-contact stiffness of a small disk falls below 400 N/m deep in half contact (the
  fingers' own stiffness softens as they close): a latched onset never "leaves" half contact;
* the free gripper stiffens as it opens (its stiffness rises towards the open end, above
  400 N/m on some logs, e.g. X = -2.15 mm on a 90 mm disk, seed 107): a contact is a *rise* of the
  stiffness with increasing X after a stretch below the level (threshold method), or a
  breakpoint where the slope of F^(X) *increases* (breakpoint method); stiffening towards the
  open end is a slope that increases with *decreasing* X, which neither counts.

Methods
-------
``"threshold"`` (thesis III.E): eq 21 on ``interval`` (0.2 mm); half contact where the stiffness
rises through :data:`CONTACT_THRESHOLD` (400 N/m) and stays above it for :data:`CONTACT_HOLD` of
travel, after having been below it; full contact likewise through
:data:`FULL_CONTACT_THRESHOLD`.  The onset uncertainty is that of a crossing somewhere inside
the interval, ``interval / sqrt(12)``.  The thesis gives no rule for transition regions, so
this method reports none.

``"breakpoint"`` (no stiffness level to set): F^ is binned on a displacement-uniform grid
(:data:`BIN_STEP`).  At every bin two straight lines, fitted to the bins within ``interval`` on
each side (prefix sums, O(n)), give the slope increase ``delta``.  Candidates are the local
maxima of delta that stand above :data:`SIGNIFICANCE_Z` robust standard deviations
(:data:`~sensgrip.estimation.periodic_error.MAD_TO_SIGMA` x the median absolute deviation) of
delta along the same path, and above as many of delta's
robust spread around the candidate (:data:`LOCAL_SPAN_WINDOWS` windows either side, its own
window left out): a significance level on the path's own scatter, not a stiffness level.  The
local level is for the encoder's periodic error, whose ripple in F^ grows with the current: on
the untouched gripper near the end of the stroke its slope swings stood above the path's
overall scatter and were taken for contacts (20 of 20 twin grasps of 70 and 74 mm disks, which
the fingers never reach, reported a releasing contact at 6.9-7.7 mm, three a clamping one);
a ripple swings both ways, so its neighbourhood is as loud as its peak, while a contact's kink
stands alone.  Candidates are taken largest first, and the windows of those already taken are
left out of a later one's neighbourhood: a contact is not ripple (the second finger's touch of
an 88 mm grasp, 0.8 mm after a slightly larger first one, had been rejected by the first's
response; ``tests/estimation/test_pose_second_touch.py``).  Two touches may also shout each other
down before either is taken (an 85 mm grasp's first touch had the second's response in its
neighbourhood, the second the path's loud closed end in its own): a candidate's neighbourhood then
also leaves out the window of its loudest later competitor above the path's level, never an
earlier one, and not at all when a bump above that level lies before it (which may be a first
touch the local level could not confirm, the candidate then the second finger's).  The open side of a candidate must
hold a whole interval (a contact is seen coming from the open gripper; the turning point at the
open end is slow, dynamic travel); the closed side may be shorter (a full contact stops the
slider) unless the path was cut by the end of the log.  Only slope increases (``delta > 0``)
are contacts.  Each candidate is then located by least squares and given its uncertainty by the profile likelihood
of a continuous hinge ``line + delta (X - X_b)+`` over the bins within ``interval`` of it: the
1-sigma interval is where the residual sum of squares exceeds its minimum by one residual
variance, the variance scaled by ``(1 + r) / (1 - r)`` for the lag-1 autocorrelation r of the
residuals (the errors of neighbouring bins are correlated: encoder periodic error, amplifier
gain pattern), and never below the grid's ``BIN_STEP / sqrt(12)``; a systematic 1-sigma is added
to it (Uncertainty, below).  (A global segmentation,
greedy binary splits of F^(X) with polynomial segments and the Bayesian information criterion,
was tried first and rejected: the smooth, non-polynomial free-gripper curve and the amplifier's
gain pattern bought spurious breakpoints on most logs.)

Naming the breakpoints: the first contact breakpoint is the proximal contact of the first
finger (half-contact onset, start of transition region I).  A breakpoint after which the
stiffness exceeds :data:`FULL_CONTACT_RATIO` times the free gripper's (the median open-side
slope before the first candidate) is the distal contact: in full contact the linkage is blocked and only the wire,
disk and hinge stiffness remain (the twin: ~10 kN/m against ~0.2 kN/m free and <= 1.1 kN/m in half
contact on 86-94 mm disks).  That breakpoint is then located again on X(F^) (:func:`lock_on_force`):
past a lock the slider stands while F^ keeps rising, so F^(X) holds too few displacement bins on
the closed side for the hinge fit (on the twin it sat 15-35 um off), while X(F^) holds plenty.
Transition region I runs from the first to the next contact
breakpoint below that ratio (the second finger's proximal contact, Table 5), region II from the
first distal breakpoint to the next one, when the data reach it.  In half contact the encoder's
periodic error swings the scan more than on the free path (its amplitude follows the current), and
the local level refused the second finger's touch on most small-disk grasps; a branch that shows no
second touch before its lock is searched again for it on F^ less its periodic error
(:func:`_second_touch`, the removal the local stiffness uses), and the touch found there is stated
with the larger of the two profiles' sigmas.  Default twin, 20 seeds, 85-95 mm
(``python benchmarks/second_touch.py``): clamping second touches found on 161 of 180 passes, was
142 (86 mm 18 of 20, was 2; 85 mm 3 of 20, was 0; 88-95 mm unchanged), 99 % within the stated 2
sigma; releasing 179 of 180, was 172.  Seeds 20-39: 161 (was 142) and 180 (was 174), 99 %.
On 85 mm the half-contact slope drifts as the finger rolls on the disk, and a pass whose search
finds nothing at the detector's window is searched once more over twice it
(:data:`SECOND_TOUCH_WIDE_WINDOWS`): clamping 180 of 180 on both seed sets (85 mm 20 of 20, |error|
0.016 / 0.019 mm median, worst 0.095 / 0.084 mm, all within the stated 2 sigma), releasing 180 of 180;
the second touches found before are unchanged.

Uncertainty: the stated 1-sigma of a breakpoint onset is the profile's statistical one and a
systematic one in quadrature, :data:`ONSET_SYSTEMATIC_SIGMA` (6 um: the detector's own offset
from the first touch on the twin's noise-free F and X, where the profile has no noise left to
see) or, for a lock that :func:`lock_on_force` could not refine, :data:`UNREFINED_LOCK_SIGMA`; a
first touch adds the encoder ripple's pull on it ("The encoder's ripple", below).
Over a log's passes only the statistical part averages down: the systematic part repeats pass
to pass (the detector's offset; the hinges' creep while the grasp is locked, which the twin
repeats on every period), so 14 passes of one grasp state no less than one pass's systematic
1-sigma (before, the tiled 92 mm reference log stated its releasing lock at 5.3 um, a 20 um
systematic divided by the square root of the passes).  The threshold method's
``interval / sqrt(12)`` is systematic in the same sense (a kink crosses the level at the same X
on every pass); its statistical part is the passes' spread.

Figures (default twin, 20 seeds, 88-94 mm, both paths, half and full contact, 240 onsets, against
the twin's true X at the first touch; ``python benchmarks/estimation_figures.py``): 5.3 um
median, worst 18.6 um; within the stated 2 sigma 100 % of the clamping and 99 % of the
releasing onsets (120 each; 82 % of all within 1 sigma: on the safe side).  Before this stop:
5.4 um, worst 43.5 um, 80 % within 2 sigma, 68 % within 1 (half contacts on 92-94 mm stated
1.4-5 um against 5-14 um errors).  On the stress twin 5.7 um median, worst 39 um, 88 % / 90 %
within 2 sigma (63 % before): its misses are half contacts on 88-90 mm, 15-39 um late on both
paths of the same seeds, the encoder's other periodic-error phases bending F^(X) over the kink,
which the profile cannot tell from the kink.

The encoder's ripple.  That bend is the encoder's position-periodic error (its 0.125 mm line's +-15 %
slope ripple on the stress twin's phases pulls the kink: stop 30's scratch probes, one stress factor at a
time, showed the phases alone give it; the doubled noise or the shunt sensor alone do not).  The
profile reads the ripple as correlated noise and cannot say how far it moved the kink.  So the
first touch is located once more on F^ less its periodic error (:func:`ripple_shift`: the removal
the local stiffness uses, its periods found on the whole branch and its sinusoids fitted within
:data:`RIPPLE_REACH_FIT_WINDOWS` of the touch), and how far it moves (its *ripple shift*) enters the
onset's systematic 1-sigma in quadrature.  It is systematic: the error repeats with X, so it is
read on each path's first pass that shows a touch and held for the path's other passes.  A fast
release, read over a widened window ("Fast releases" below), takes no shift: over 0.3-0.7 mm the
0.125 mm line averages out, and the shift read there doubled the stated 1-sigma of 4 of the robot
sessions' 79 lift-offs (0.09-0.14 -> 0.16-0.27 mm), all within 2 sigma before (not examined
further: the stage's ringing, nearly periodic in X at a steady release speed, lies in the removal's
band, and the profile's sigma there already holds it).  The
location itself is kept: taking the de-rippled one instead (tried, seeds 0-5 of the default twin)
moved 92 mm clamping onsets +5 um and the worst 12 -> 16 um, the removal lending part of the kink
to its sinusoids.  The second finger's touch already states the larger of its two profiles'
sigmas (:func:`_second_touch`); locks are located on X(F^), where the ripple does not bend a kink.
``python benchmarks/estimation_figures.py [--first-seed 20]`` (88-94 mm, both paths, half and full
contact, 120 onsets per path): the stress twin's onsets within the stated 2 sigma went 89 % / 91 %
-> 98 % / 100 % (clamping / releasing, seeds 0-19) and 80 % / 84 % -> 96 % / 98 % (seeds 20-39),
its model diameters 93 % -> 97 % and 89 % -> 98 %; the default twin's onsets 100 % / 100 % and
98 % / 100 % -> 100 % / 100 %, its diameters 99 % / 98 % -> 100 % / 100 %; no onset, diameter or
error moved.  On the half-contact onsets alone (``python benchmarks/onset_ripple.py --first-seed 20
--seeds 10``, 40 per path and twin) the stress twin's went 78 % / 80 % -> 98 % / 100 % within 2 sigma
(88 mm 50 % -> 100 %), its stated 1-sigma 6.6 / 6.5 -> 8.0 / 8.5 um median; the default twin's stayed
at 100 %, 9.5 / 9.7 -> 9.9 / 11.3 um.  The robot sessions'
clamping half-contact onsets (``python benchmarks/session_robot_grasps.py``, 20 rigs, 79 onsets):
87 % -> 96 % within 2 sigma, stated 7 -> 8 um median.  Cost: ~2.5 ms per
path of a log (the periods' search on the branch, the local fit), once per path however long the log.

The reading's own error.  The ripple shift says how far the encoder's error may have moved a first
touch; it does not move it back, and the error repeats with X, so it bends the touch of a disk the same
way on every pass: on the default twin, whose encoder holds the same phases on every rig, the 85 mm
clamping touches read 22 um late (median of 20 rigs, worst 55 um).  With ``reading``
(:data:`ReadingCorrection`; :func:`~sensgrip.estimation.analyze.analyze` passes it when the calibration
holds the scale's lines) each path's first branch that shows a touch has the error per ampere of coil
current fitted on its free path below the touch, through F^'s own response to it
(:mod:`sensgrip.estimation.reading_error`: the kink is bent by ``B[e] - k e``, F^'s response less the
mapping, whose amplitude jumps with the stiffness ``k`` at the touch), its X and F^ corrected about the
touch, and the touch located again there (:func:`_local_kink`; kept where it was when the kink leaves
half a window).  The move and the error's 1-sigma at the touch (in the systematic part, in quadrature)
are held for the path's other branches, as the ripple shift is, which stays read on the reading as
measured.  ``python benchmarks/onset_encoder_phase.py [--first-seed 20] [--angular-frequency 0.1]`` (20
rigs per twin, 85-94 mm, both paths, against the twin's true X at the first touch; median |error|
(worst) before -> after, clamping / releasing): the default twin 6.9 (54.9) -> 6.6 (30.7) / 5.2 (81.0)
-> 3.8 (24.0) um (seeds 20-39: 6.8 (50.8) -> 5.4 (46.5) / 5.3 (66.9) -> 3.3 (12.8)); with the encoder's
phases drawn per rig 7.6 (68.1) -> 7.0 (17.5) / 7.1 (56.3) -> 3.4 (44.3) (seeds 20-39: 7.9 (51.7) -> 6.1
(24.7) / 7.6 (79.8) -> 4.0 (30.5)); the stress twin 7.1 (35.7) -> 7.5 (23.3) / 5.8 (43.9) -> 4.7 (29.2);
on 88-94 mm alone the worst of both paths 13.9 / 39.1 / 36.7 -> 14.6 / 29.2 / 16.8 um (default / stress
/ drawn phases; seeds 20-39: 20.3 / 37.7 / 26.0 -> 14.7 / 26.4 / 24.7); at 0.1 rad/s, where F^'s
response no longer cancels eq 19's ``-K e`` (a model of the mapping alone put an 85 mm lift-off 83 um
off there, stop 34's scratch probe), the default twin 7.2 (104.6) -> 6.0 (38.8) / 9.3 (71.8) -> 5.7
(11.7), its 88-94 mm worst 74.4 / 41.5 / 76.7 -> 26.0 / 24.3 / 26.8 um.  Within the stated 2 sigma
96-100 % throughout (95-100 % before).  What is left is the detector's own offset (the clamping touches'
median +5-7 um, :data:`ONSET_SYSTEMATIC_SIGMA`), which the phases had partly cancelled on the default
twin's 88-92 mm disks (their clamping medians rose by 0.3-4.2 um).  Cost: ~26 ms per path (nine F^
evaluations over ~2 mm of the branch), once per path however long the log.

The locks (full-contact onsets, :func:`lock_on_force`): the closed side of a lock holds only
48-67 um of travel on 92 mm, so the F^(X) hinge may not sit closer than :data:`MIN_SEGMENT_BINS`
bins (50 um) to the closed end, and each lock is located again on X(F^), binned on a grid of F^
that is one displacement bin of the approach.  That grid is the approach's own stiffness, the
slope of F^'s straight line over the window before the first location (:func:`_approach_slope`).
It was the breakpoint's stiffness before the kink, the hinge fit's local slope, which the
encoder's 0.125 mm line swings and, on the releasing path, the hinges' creep while the grasp was
locked flattens over the last ~0.1 mm before the lift-off.  The twin's releasing 92 mm locks
(tests/estimation/test_pose_twin_lock.py) showed local slopes of 14, 150 and -2960 N/m on
approaches of 440-500 N/m: a slope <= 0 left the lock unrefined on F^(X) (-20 to -26 um), a
small one made a grid too fine to reach past the lock (the profile sat on the ripple, -50 um),
and the rule that refused to refine a flat local slope (:data:`LOCK_APPROACH_RISE`, then read on
that slope) had been set on seeds whose line over the window rises ~90 mN.  ``python
benchmarks/estimation_figures.py [--first-seed 20]`` (88-94 mm, both paths, against the reading
at the true lock; seeds 0-19 / 20-39): median (worst) 3.0 (21.3) -> 2.6 (13.5) um / 2.0 (47.5) ->
1.5 (12.4) um, the stress twin 3.3 (20.0) -> 3.0 (15.1) / 2.4 (24.5) -> 2.0 (13.2) um; on every
disk of the run (85-95 mm) worst 15.0 / 13.8 um (stress 15.1 / 13.2), within the stated 2 sigma
100 %.  A scratch probe of stop 35 over the same 40 rigs found a stress-twin 91 mm clamping lock
136 um off with a stated 19 um before, 1.5 um after; over its locks the errors' rms was ~4 um
against a median 1-sigma of 9-11 um: the stated 1-sigma is wide, not tightened.  Not seen: a
lock at the end of the stroke whose slider travels only ~15 um past it (91 mm: 13 of 180 and 21
of 186 true locks, 0.05-0.07 N on the distal phalanx): the X(F^) location needs a kink of F^(X) to
start from, and three displacement bins hold none.  Two model-free corrections of the F^(X) hinge
were measured on the 40 releasing locks and rejected: a shorter closed side (3 bins)
put the 92 mm locks 10-28 um late (the bins at the closed end mix the turning point's samples);
shifting the clamping lock by the creep the locked segment shows moved as many the other way.

The half-contact onsets lie ~4 um after the first sample of contact
force, a bias of the twin's own force: on its noise-free true F and true X (seeds 0-5, 88-94 mm)
the drive force keeps the free slope for the first 5-9 um after the touch and the detector
finds the kink there (not the disk law's rounding: a 100 times shorter ``disk_transition``
leaves it unchanged; the cause is not identified); it is in :data:`ONSET_SYSTEMATIC_SIGMA`,
not corrected (a constant taken from the twin).  The regression absorbs a common bias; the
model's inverse reads it as 10-20 um of diameter.

Fast releases.  A robot's grasp controller (:func:`sensgrip.online.controller.run_grasp`) closes at
2 mm/s but opens at 1 A/s, and the slider leaves the contact at 4-7 mm/s, ringing with the stage:
F^'s error there swings +-10 mN at ~18 Hz (a 55 ms period that the dynamics correction's 51 ms
derivative window does not resolve), which on F^(X) is a slope ripple of +-0.2 kN/m, as large as the
first finger's lift-off kink (~0.2 kN/m on ~0.2 kN/m free).  On 0.2 mm windows (40-60 samples, against
100-200 on the clamping pass) that kink stood 3-5 robust sigmas above the scan's scatter, below
:data:`SIGNIFICANCE_Z`; a locked grasp's lift-off from the lock stood out instead and, being the
branch's first kink, was named the half-contact onset, ~2 mm above the true one (20 twin rigs x 4
controller grasps, ``benchmarks/session_robot_grasps.py``: 22 of 80 releasing half-contact onsets found,
15 of them on the lock, 1.9-2.0 mm off at +-6 um; no full-contact one; nothing said).  Three rules, for the releasing path only
(the clamping path, and every slow pass, are read as before):

* the slope windows of a releasing branch span :data:`RELEASE_WINDOW_TIME` (0.1 s, two periods of the
  ringing) of its travel-weighted median speed, at least ``interval`` (a pass at <= 2 mm/s keeps
  it) and at most :data:`RELEASE_MAX_WINDOW` (0.7 mm, the first finger's half contact before the
  second finger's lift-off).  A branch whose 0.1 s covers more (faster than 7 mm/s) is too fast to
  resolve: its half-contact onset is dropped, and a note says so;
* a releasing branch's first kink that is lock-stiff (:data:`FULL_CONTACT_RATIO`) is the lock, not the
  half contact (a clamping branch's too, since stop 36: "Fast closings");
* a releasing branch that leaves a grasp (the clamping branch before it turned past the clamping
  half-contact onset: a lift-off must follow) and shows no half-contact onset, or one more than
  :data:`MAX_RELEASE_SHIFT` above the clamping onset (the lock's or the second finger's) or as far
  below it (a kink of the free path, which stiffens as the gripper opens), has its
  lift-off sought where the hinges' creep can have moved it, :data:`RELEASE_SEARCH_BELOW` below to
  :data:`RELEASE_SEARCH_ABOVE` above the clamping onset, at :data:`RELEASE_GUIDED_Z` robust sigmas
  (only where it lies is asked, not whether it is there).  Found, it is located and given its
  uncertainty as any breakpoint; not found, a note says so, and so does one for a locked grasp
  whose releasing branch shows no lock.  The notes are :attr:`PoseResult.notes` (``analyze`` carries them).

Figures (same benchmark, 20 rigs): 79 of 80 releasing half-contact onsets found, |error| 0.015 mm
median, 0.208 mm worst, 63 % within 0.02 mm, stated 1-sigma 0.025 mm median (0.136 worst), all within
2 sigma, the one missing noted (its best kink stood at 2.9 robust sigmas); 15 of 31 full-contact ones,
0.007 mm median, 0.015 mm worst, all within 2 sigma (the 16 missing follow a clamping pass whose lock
was not detected either: the 2 N grasps of 93 mm disks barely lock).  The errors follow the stated
sigma, which the ringing sets: most lift-offs are found to 0.02-0.03 mm, a few at +-0.1 mm.
Experiment 2's slow logs are unchanged: the same onsets, notes and diameters to the last digit on
88-94 mm, seeds 3-4, and tests/estimation's reference analyses pass as they were.

The widened window also let the scan take a second kink right above the first finger's lift-off as
the second finger's: a kink within one window of a branch's first lies in the first's own response
(its profile spans the window either side) and is no transition region's end, on either path, as
:func:`_second_touch` already held its finds (``python benchmarks/second_touch.py
--controller-speed-mm-s 2``, 20 rigs x 85-95 mm: releasing second lift-offs 100 found, 85 % within 2
sigma, worst 0.617 mm short at 0.21 mm, 17 of them on 85 mm 0.51 mm short -> 77 found, 100 %, worst
0.073 mm; every clamping figure, Experiment 2's second touches on seeds 0-39 and the robot sessions
unchanged; tests/estimation/test_pose_fast_release.py).

Fast closings.  With the stage dynamics (:class:`~sensgrip.estimation.force.StageDynamics`), F^
removes ``m x'' + c x'`` read through the 51 ms derivative window, which spreads the slider's change of
speed at the touch (the drive stiffens, the slider slows) over ~v x 51 ms of travel about the kink: F^(X)
bends there instead of kinking, and a 0.2 mm profile at 4-5 mm/s (0.25 mm of bend) reads the bend as
the kink, late (with the twin's true derivatives the touch is exact, stop 35's scratch probe).  So a
clamping branch's first touch is located again over :data:`CLOSING_WINDOW_TIME` (0.1 s) of the slider's
travel either side, at its mean speed over the ``interval`` of approach before the touch
(:func:`closing_window`, :func:`_fast_closing_touch`), when that is longer than ``interval``: beyond
2 mm/s at the default 0.2 mm.  The bend is then a small part of what the profile reads, and the lines
on either side place the kink.  The widened profile's location is taken in a share rising linearly
from 0 at ``interval`` to 1 at :data:`CLOSING_BLEND` (1.5) times it, the rest the detector's, so that
a touch moves continuously with the speed (a robot's 2 mm/s closing sits where the widening starts).
The window stops short of the branch's next kink (:data:`CLOSING_NEXT_SHARE` of the way to the second
finger's touch or the lock, once the branch reaches a widened window past that kink), and the reading's
correction and the ripple shift read the same window.  ``python benchmarks/onset_encoder_phase.py
--angular-frequency W`` (20 rigs per twin, 85-94 mm;
the clamping touches' median error and share within 2 sigma over the default, stress and drawn-phase
twins, before -> after): 0.6 rad/s (2.5-3 mm/s at the touch) +13-14 um, 61-87 % -> +6-7 um, 94-99 %;
1 rad/s (4-5 mm/s) +48-49 um, 17-23 % -> +3-5 um, 98-100 %; 1.5 rad/s (6-8 mm/s) +93-99 um, 4-10 % ->
+8 um, 81-97 %, its 88-90 mm touches still +16 to +35 um, where the window stops short of the second
finger's touch (``analyze`` notes a closing that fast, its SPEED_SMEARED).  Since the second touch is
also sought over twice the window (:data:`SECOND_TOUCH_WIDE_WINDOWS`; at 1.5 rad/s found on 154 of
180 clamping passes, was 79) it caps more of these windows: +8-9.5 um median, 80-97 %, the worst
unchanged.  Faster still the first touch
need not stand out of the scan at all: on the 94 mm disk at 1.5 rad/s (seeds 9 and 10 of the default
twin) the first kink was the lock, 2.4 mm past the touch, named the half-contact onset, and the model
read an 88.8 mm disk.  A clamping branch's lock-stiff first kink (:data:`FULL_CONTACT_RATIO`) is now
the lock, as a releasing one's was ("Fast releases"): no half-contact onset is read from that pass, and
a note says why (tests/estimation/test_pose_fast_closing.py).

The second finger's touch (transition region I's end) is located again the same way, between the
first touch and the lock: its kink is a change of speed too, and it keeps the detector's 1-sigma as a
floor (``python benchmarks/second_touch.py --angular-frequency W``, 20 rigs x 85-95 mm, clamping:
1 rad/s |error| 0.020 -> 0.007 mm median, within 2 sigma 78 -> 97 %, within 0.02 mm 49 -> 92 %, the
worst, a 94 mm second touch found 0.43 mm off, is the search's and stays; 0.6 rad/s 0.010 -> 0.009 mm,
91 % either way).  A lock is located on X(F^), where the slider nearly stands (-6 to -2 um median at
1 rad/s, scratch probe), and is not moved.  Experiment 2 at the thesis's 0.3 rad/s is read as before:
the onset, second-touch and estimation benchmarks print the same figures to the digit.  A robot's
2 mm/s closing sits where the widening starts: its touches (``python benchmarks/session_robot_grasps.py``)
keep their errors to the digit, and the largest stated 1-sigma falls from 65 to 57 um.

Part-way branches.  A branch whose lowest X lies more than ``interval`` above the log's open end
starts part-way, possibly in contact, and cannot show the first contact: it is searched only for
the full contact, past the path's half-contact onset.  A robot's log breaks the premise that each
path has a branch from the open end in two ways, and each lost a path's onsets without a word: a
release that opens wider than the grasp started (the clamping branch then is part-way against the
release's lower end: the clamping onset, the diameter's, was lost), and a log that stops during the
release (the releasing branch never reaches the open end).  So for a path with no branch from the
open end, a part-way branch is searched when the other path shows it free where it must be: a
clamping branch when the releasing lift-off lies more than ``interval`` above its lowest X plus
the most the lift-off rises above the clamping touch (:data:`RELEASE_SEARCH_ABOVE`; or the
releasing path, searched and never too fast, shows no contact at all), a releasing one when it
reaches more than ``interval`` below the clamping half-contact onset less the most a lift-off lies
below it (:data:`RELEASE_SEARCH_BELOW`): the window below the onset is then free travel.  Otherwise a note says that path was not searched, when the other path
touched.  Logs whose paths both have a branch from the open end (every Experiment 2 log of 1.5
periods or more) are read exactly as before.

Streaming: every function takes the samples of one path as arrays and keeps no state, so a
monitor can call it on the window gathered so far.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy.ndimage import median_filter

from sensgrip.errors import InputError
from sensgrip.estimation.local_stiffness import PERIODIC_WINDOW_PER_INTERVAL, without_periodic_error
from sensgrip.estimation.stiffness import BranchDirection, drive_stiffness, split_branches
from sensgrip.estimation.periodic_error import bin_on_grid, lag1_autocorrelation, median, robust_sigma
from sensgrip.mechanics.contact import Pose
from sensgrip.units import MM
from sensgrip.validation import (
    as_signal,
    readonly_owned,
    require_choice,
    require_finite,
    require_positive,
    require_same_length,
)

if TYPE_CHECKING:
    from sensgrip.estimation.reading_error import CorrectedStretch

__all__ = [
    "ESTIMATED_POSES",
    "BIN_STEP",
    "BRANCH_HYSTERESIS",
    "CLOSING_BLEND",
    "CLOSING_NEXT_SHARE",
    "CLOSING_WINDOW_TIME",
    "CONTACT_HOLD",
    "CONTACT_THRESHOLD",
    "FULL_CONTACT_RATIO",
    "LOCAL_SPAN_WINDOWS",
    "ReadingCorrection",
    "closing_window",
    "UNREFINED_LOCK_SIGMA",
    "ONSET_SYSTEMATIC_SIGMA",
    "LOCK_APPROACH_RISE",
    "MAX_RELEASE_SHIFT",
    "RELEASE_GUIDED_Z",
    "RELEASE_MAX_WINDOW",
    "RELEASE_SEARCH_ABOVE",
    "RELEASE_SEARCH_BELOW",
    "RELEASE_WINDOW_TIME",
    "RIPPLE_REACH_FIT_WINDOWS",
    "FULL_CONTACT_THRESHOLD",
    "CODE_DTYPE",
    "METHODS",
    "ContactOnset",
    "Path",
    "Pose",
    "PoseResult",
    "TransitionRegion",
    "detect_contact",
    "detect_contact_onsets",
    "label_paths",
    "lock_on_force",
    "path_breakpoints",
    "path_runs",
    "ripple_shift",
]

#: the poses a grasp is segmented into (II.A, Fig. 1).  The strategy assumes the proximal
#: phalanx touches first (II.A, assumption 5), so the model's DISTAL_ONLY pose is never estimated.
ESTIMATED_POSES: tuple[Pose, ...] = (Pose.NO_CONTACT, Pose.HALF_CONTACT, Pose.FULL_CONTACT)

#: thesis III.E / II.G2 contact level ("400 Nm/rad" in the text; N/m by its use) [N/m]
CONTACT_THRESHOLD = 400.0
#: full-contact level of the threshold method [N/m]; the thesis gives none: assumed, between the
#: twin's half-contact (<= 1.1 kN/m) and full-contact (~10 kN/m) stiffness on 86-94 mm disks
FULL_CONTACT_THRESHOLD = 2000.0
#: a crossing counts once the stiffness stays above the level for this much travel [m]
#: (as benchmarks/twin_figures.py used it, so one noisy estimate does not count)
CONTACT_HOLD = 0.05e-3
#: full contact: stiffness after the breakpoint over the free gripper's, [-] (module notes)
FULL_CONTACT_RATIO = 10.0
#: grid step of the breakpoint method [m]: 5 um, a fifth of the 0.02 mm onset target
BIN_STEP = 5.0e-6
#: reversal of X that confirms a turning point when paths are split on the position [m]: above the
#: encoder's periodic error at full current (13 um, sensgrip.devices.encoder) and its 1 um count
BRANCH_HYSTERESIS = 50.0e-6
#: samples of the running median of X that splits the paths (label_paths): a reading off for one
#: or two samples is no turning point.  One encoder sample 60 um high, before the touch, had split
#: the clamping pass there; the pass after it did not start from the open gripper, was never
#: searched, and the grasp's clamping onsets were lost (user walkthrough, 92 mm)
GLITCH_MEDIAN = 5
#: least travel of a pass between two passes of the other direction [m]: a shorter reversal (a bump
#: of the reading, a vibration of the slider) is part of the pass it interrupts.  One contact window
#: (0.2 mm, the default ``interval``): a shorter pass cannot show a contact by itself; a 40 ms, 50 um
#: bump had split a clamping pass like the glitch above
MIN_PASS_TRAVEL = 0.2e-3
#: most breakpoints per path: 4 contacts (2 fingers x 2 phalanges) plus 2 for shape
MAX_BREAKPOINTS = 6
#: fewest bins on each side of a breakpoint [-]: 0.05 mm at BIN_STEP
MIN_SEGMENT_BINS = 10
#: least time the slope windows of a releasing branch span [s] (module notes, "Fast releases"): the
#: window is ``max(interval, RELEASE_WINDOW_TIME v)`` at the branch's travel-weighted median speed v.
#: F^'s error on a robot's release rings with the stage (~18 Hz, +-10 mN, a 55 ms period; the 51 ms
#: derivative window of the dynamics correction does not resolve it), a slope ripple of +-0.2 kN/m
#: at 4-7 mm/s, as large as the first finger's lift-off kink; 0.1 s holds two periods.  0.15 s
#: reached the second finger's lift-off (0.7 mm above the first) and lost half of the onsets
#: (8 twin rigs x 4 controller grasps, scratch probe); a slow pass (v <= 2 mm/s) keeps ``interval``
RELEASE_WINDOW_TIME = 0.1
#: least time the hinge profile about a clamping branch's first touch spans [s] (module notes, "Fast
#: closings"): the touch is located again over ``CLOSING_WINDOW_TIME v`` either side, v the slider's
#: mean speed over the ``interval`` of approach before the touch, when that is longer than ``interval``
#: (:func:`closing_window`).  The stage-dynamics
#: term reads the slider's speed change at the touch through the 51 ms derivative window
#: (sensgrip.estimation.force.DYNAMICS_WINDOW), which bends F^(X) over ~v x 51 ms about the kink; a
#: profile whose window is not several times that reads the bend as the kink.  Twin, 10 rigs x 85-94 mm,
#: first touch on the reading (scratch probe, on the speed's travel-weighted median, as the release's
#: window reads it; benchmarks/onset_encoder_phase.py measures analyze's with the mean speed):
#: at 4-5 mm/s (1 rad/s) +33 to +52 um median on the 0.2 mm window, +4 to +12 um at 0.1 s, +4 to +17 at
#: 0.08 s, +26 to +35 at 0.06 s; at 2.4-2.9 mm/s (0.6 rad/s) +7 to +17 -> -1 to +8 um (85 mm: +27 on
#: both, its slow-grasp offset +17); the stress twin likewise
CLOSING_WINDOW_TIME = 0.1
#: widened window [-], in units of ``interval``, from which its profile alone places a fast closing's touch;
#: from ``interval`` to it the touch moves linearly from the detector's location to the widened profile's
#: (:func:`_closing_weight`), so that it moves continuously with the speed: 1.5, i.e. 2-3 mm/s at the
#: default 0.2 mm (the robot controller's 2 mm/s sits at the start, Experiment 2 at 0.6 rad/s within)
CLOSING_BLEND = 1.5
#: share of the travel from the first touch to the branch's next kink (the second finger's touch, the
#: lock) that the widened window may span [-]: a window that reaches the next kink reads its slope
#: increase into the first touch's
CLOSING_NEXT_SHARE = 0.9
#: longest slope window of a releasing branch [m]: the first finger's half contact on the release
#: spans its lift-off to the second finger's, 0.7-0.8 mm (the clamping's transition region I on 86-94
#: mm disks), and a longer window reads the second lift-off into the first's slopes.  A release whose
#: RELEASE_WINDOW_TIME covers more (faster than 7 mm/s) is too fast to resolve: its lift-off is not
#: reported, and a note says so
RELEASE_MAX_WINDOW = 0.7 * MM
#: largest rise of a release's lift-off above the clamping onset before it that is read as the hinges'
#: creep [m]: twice the thesis's 0.5 mm between the clamping and the releasing contact in
#: transition region I (III.H, Fig. 18); the twin's Session grasps (Experiment 2's speed, 2 s held)
#: rise 0.38-0.60 mm as detected, 0.25-0.50 mm true (seeds 1-2, 89-95 mm, scratch probe), a robot's
#: controller grasps 0.07-0.27 mm.  A releasing half-contact onset that lies higher is not the first
#: finger's lift-off (the lock's or the second finger's), and one that lies as far below the clamping onset
#: is a kink of the free path (the twin's 1 rad/s 85 mm grasp, random encoder phases, seed 13: -0.07 mm for a
#: lift-off at 5.85 mm, tests/estimation/test_pose_release_below.py); the relaxation fit reads a release whose
#: contact ends higher, or shows none, as missed (sensgrip.estimation.relaxation, "Samples used")
MAX_RELEASE_SHIFT = 1.0 * MM
#: where a lift-off the branch's own scan did not show is sought, above the clamping onset [m]: the
#: Session grasps' largest detected rise (0.60 mm, above), short of the second finger's lift-off
#: (0.7-0.8 mm above the first finger's, the clamping's transition region I)
RELEASE_SEARCH_ABOVE = 0.6 * MM
#: ... and below it [m]: the hinges' creep only moves the lift-off up; one default interval of margin
#: for the clamping onset's own error and the reading's drift over the hold
RELEASE_SEARCH_BELOW = 0.2 * MM
#: significance of a lift-off sought in that range [-], against SIGNIFICANCE_Z (6) for a kink sought
#: along the whole path: the range holds one to four windows instead of tens, and a lift-off is
#: known to be there (the grasp was in contact at the turn); only where it lies is asked
RELEASE_GUIDED_Z = 3.0
#: pose-detection methods
METHODS = ("breakpoint", "threshold")
#: dtype of the per-sample pose and path codes (0..2 and +-1): one byte, so the two code arrays of
#: a 1e7-sample log are 20 MB of new memory instead of 160 MB (first touch of fresh pages was
#: a third of the analysis's time on this project's VMs: benchmarks/analyze_profile.py)
CODE_DTYPE = np.int8


class Path(enum.StrEnum):
    """Direction of travel: clamping (X increasing) or releasing (X decreasing)."""

    CLAMPING = "clamping"
    RELEASING = "releasing"

    @classmethod
    def from_direction(cls, direction: BranchDirection) -> Path:
        return cls.CLAMPING if direction == BranchDirection.CLAMPING else cls.RELEASING


@dataclass(frozen=True, slots=True)
class ContactOnset:
    """One contact onset on one path.

    Parameters
    ----------
    pose : Pose
        Pose entered with increasing X: HALF_CONTACT (first proximal touch) or FULL_CONTACT
        (first distal touch).
    path : Path
    x : float
        Slider position of the onset [m].
    t : float
        Time at which the first branch searched (one coming from the open end) passes ``x`` [s].
    uncertainty : float
        1-sigma uncertainty of ``x`` [m].
    index : int
        The sample at that time.
    method : str
        ``"threshold"`` or ``"breakpoint"``.
    passes : int
        Passes of the path whose onsets ``x`` combines [-] (:func:`detect_contact_onsets`).
    spread : float
        Largest minus smallest of those passes' onsets [m] (0 for one pass).
    """

    pose: Pose
    path: Path
    x: float
    t: float
    uncertainty: float
    index: int
    method: str
    passes: int = 1
    spread: float = 0.0

    def __post_init__(self) -> None:
        if self.pose not in (Pose.HALF_CONTACT, Pose.FULL_CONTACT):
            raise InputError(f"ContactOnset: pose must be HALF_CONTACT or FULL_CONTACT, got {self.pose!r}")
        if not isinstance(self.path, Path):
            raise InputError(f"ContactOnset: path must be a Path, got {self.path!r}")
        for name in ("x", "t", "uncertainty"):
            if not math.isfinite(getattr(self, name)):
                raise InputError(f"ContactOnset: {name} must be finite, got {getattr(self, name)!r}")
        if self.uncertainty < 0.0:
            raise InputError(f"ContactOnset: uncertainty must be >= 0 [m], got {self.uncertainty!r}")


class TransitionRegion(NamedTuple):
    """A transition region (Table 5) as a displacement interval of one path.

    ``pose`` is the pose entered: HALF_CONTACT for region I (first to last proximal touch),
    FULL_CONTACT for region II (first to last distal touch); ``x_start <= x_end`` [m].
    ``end_uncertainty`` is the 1-sigma of ``x_end``, the second finger's touch [m]: the
    breakpoint's statistical one and :data:`ONSET_SYSTEMATIC_SIGMA`, combined over the passes as
    the onsets' are (one branch's region, inside the detector, carries the statistical part
    only); the start's is the onset's.
    """

    pose: Pose
    path: Path
    x_start: float
    x_end: float
    end_uncertainty: float = 0.0

    @property
    def width(self) -> float:
        """``x_end - x_start`` [m] (Table 5's Delta X_act)."""
        return self.x_end - self.x_start


@dataclass(frozen=True, slots=True, eq=False)
class PoseResult:
    """Poses of a log.

    Parameters
    ----------
    onsets : tuple of ContactOnset
        Detected onsets, clamping path first, in increasing X.
    pose : numpy.ndarray
        Pose code per sample (:class:`Pose` values), :data:`CODE_DTYPE`.
    path : numpy.ndarray
        Path per sample: +1 clamping, -1 releasing, :data:`CODE_DTYPE`.
    transition_regions : tuple of TransitionRegion
    method : str
    notes : tuple of str
        What the detector could not see, in words (a release too fast to resolve: module notes,
        "Fast releases"); empty when nothing is missing.
    """

    onsets: tuple[ContactOnset, ...]
    pose: np.ndarray
    path: np.ndarray
    transition_regions: tuple[TransitionRegion, ...]
    method: str
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        # arrays detect_contact_onsets made and froze are kept (no 80 MB copies on a 1e7-sample log)
        pose, path = readonly_owned(self.pose, CODE_DTYPE), readonly_owned(self.path, CODE_DTYPE)
        if pose.shape != path.shape or pose.ndim != 1:
            raise InputError(f"PoseResult: pose and path must be 1-D of one length, got {pose.shape}, {path.shape}")
        object.__setattr__(self, "pose", pose)
        object.__setattr__(self, "path", path)
        object.__setattr__(self, "onsets", tuple(self.onsets))
        object.__setattr__(self, "transition_regions", tuple(self.transition_regions))
        notes = tuple(self.notes)
        if not all(isinstance(n, str) for n in notes):
            raise InputError(f"PoseResult: notes must be strings, got {notes!r}")
        object.__setattr__(self, "notes", notes)

    def onset(self, pose: Pose, path: Path) -> ContactOnset | None:
        """The onset of ``pose`` on ``path``, or None when it was not detected."""
        for o in self.onsets:
            if o.pose == pose and o.path == path:
                return o
        return None

    @property
    def contact_detected(self) -> bool:
        """Whether any onset was detected."""
        return bool(self.onsets)

    def transition_width(self, pose: Pose, path: Path) -> tuple[float, float] | None:
        """The width of the transition region entering ``pose`` on ``path`` and its 1-sigma [m], or None.

        Region I (``pose`` HALF_CONTACT) is the second finger's lag behind the first, region II
        (FULL_CONTACT) the second lock's behind the first (Table 5).  The region's two ends are each a
        located kink, so the width's sigma is theirs in quadrature: the region's ``end_uncertainty``
        and the onset's ``uncertainty`` at its start.  The offline analysis, the monitor and the CLI
        all read the lag here (a seen lag once counted as exact in one and not in the other).  None
        when no such region was found.
        """
        region = next((r for r in self.transition_regions if r.pose == pose and r.path == path), None)
        if region is None:
            return None
        first = self.onset(pose, path)
        start_sigma = 0.0 if first is None else first.uncertainty
        return region.width, math.hypot(region.end_uncertainty, start_sigma)


# -- paths ---------------------------------------------------------------------------------------

def label_paths(position: ArrayLike, *, signal: ArrayLike | None = None, hysteresis: float | None = None) -> np.ndarray:
    """Path per sample (+1 clamping, -1 releasing) from the turning points of a signal.

    Parameters
    ----------
    position : array
        Slider position X [m].
    signal : array, optional
        Signal whose turning points split the paths, e.g. a clean commanded current [A]; default
        the position itself.
    hysteresis : float, optional
        Reversal confirming a turning point [unit of the signal]; default
        :data:`BRANCH_HYSTERESIS` for the position, 0 for another signal.

    Returns
    -------
    numpy.ndarray
        :data:`CODE_DTYPE` codes; a turning sample belongs to the branch that ends there.

    Notes
    -----
    On the position (no ``signal``), the turns are found on its running median over
    :data:`GLITCH_MEDIAN` samples and then set on the reading's own extremum (a clean reading
    keeps its unfiltered turns exactly), and a reversal that travels less than
    :data:`MIN_PASS_TRAVEL` between two passes of the other direction is joined to the pass it
    interrupts.
    """
    x = as_signal("label_paths", "position", position, "m", min_samples=2)
    sig = x if signal is None else as_signal("label_paths", "signal", signal, "-", min_samples=2)
    require_same_length("label_paths", position=x, signal=sig)
    h = (BRANCH_HYSTERESIS if signal is None else 0.0) if hysteresis is None else hysteresis
    if signal is None and x.size >= GLITCH_MEDIAN:
        # a reading that jumps for a sample or two and comes back is no turning point of the slider
        sig = _running_median(x, GLITCH_MEDIAN)
    codes = np.zeros(x.size, dtype=CODE_DTYPE)
    branches = split_branches(sig, h)
    ends = [br.stop for br in branches]
    if signal is None and sig is not x:
        # each turn on the reading's own extremum over its branch and the next (the filter's plateau
        # may hold it elsewhere, and a lock where the slider stands needs its samples), the glitches
        # the median removed left out: on a clean reading the turns are the unfiltered ones
        start = 0
        for k, br in enumerate(branches[:-1]):
            a, b = _turn_reach(sig, br.stop - 1, h, int(br.direction), start, branches[k + 1].stop)
            u = x[a:b] if br.direction > 0 else -x[a:b]
            seg = np.where(np.abs(x[a:b] - sig[a:b]) <= 0.5 * h, u, -np.inf)
            ends[k] = a + int(np.argmax(seg)) + 1
            start = ends[k] - 1
    start = 0
    for br, end in zip(branches, ends):
        # the direction of X on the branch (the signal may be a current, whose sign convention is +x)
        codes[start:end] = int(br.direction)
        start = end - 1  # the turning sample belongs to the branch that ends there
    if signal is None:
        # a reversal that travels less than MIN_PASS_TRAVEL between two passes of the other direction
        # interrupts one pass (a bump of the reading, the arm shaking the slider), it is not a pass
        runs = path_runs(codes)
        for a, e, _ in runs[1:-1]:
            if float(np.ptp(sig[a:e])) < MIN_PASS_TRAVEL:
                codes[a:e] = codes[a - 1]  # the pass before it, as merged so far (a vibration's many reversals)
    return codes


def _running_median(x: np.ndarray, size: int) -> np.ndarray:
    """``scipy.ndimage.median_filter(x, size=size, mode="nearest")``, the same values.

    For the 5 samples of :data:`GLITCH_MEDIAN`, by the min/max selection network
    ``med3(e, max(min(a, b), min(c, d)), min(max(a, b), max(c, d)))`` over the five shifted
    copies, block by block (a median selects one of the samples, so no arithmetic can differ):
    the rank filter keeps a sorted window per sample, several times the cost on a long log.
    """
    if size != 5:
        return median_filter(x, size=size, mode="nearest")
    n = x.size
    out = np.empty(n)
    for a in range(0, n, _SCAN_BLOCK):
        b = min(a + _SCAN_BLOCK, n)
        seg = x[np.clip(np.arange(a - 2, b + 2), 0, n - 1)]  # the log's end samples repeated ("nearest")
        s0, s1, s2, s3, s4 = (seg[k:k + b - a] for k in range(5))
        low = np.maximum(np.minimum(s0, s1), np.minimum(s2, s3))
        high = np.minimum(np.maximum(s0, s1), np.maximum(s2, s3))
        np.maximum(np.minimum(s4, low), np.minimum(np.maximum(s4, low), high), out=out[a:b])
    return out


def _turn_reach(sig: np.ndarray, turn: int, h: float, direction: int, lo: int, hi: int) -> tuple[int, int]:
    """The samples about a turning point of ``sig`` within ``h`` of its extremum, inside ``[lo, hi)``:
    where the unfiltered extremum can lie (label_paths).  Searched outwards in blocks, so that a
    slider standing for seconds at a lock costs its own length and a clean turn a few samples."""
    level = sig[turn]
    far = (lambda v: v < level - h) if direction > 0 else (lambda v: v > level + h)

    def edge(end: int, limit: int, back: bool) -> int:
        # from ``end`` towards ``limit`` in doubling blocks: the first sample beyond h of the level
        step = 256
        while end != limit:
            other = max(end - step, limit) if back else min(end + step, limit)
            a, b = (other, end) if back else (end, other)
            hit = np.flatnonzero(far(sig[a:b]))
            if hit.size:
                return a + int(hit[-1]) + 1 if back else a + int(hit[0])
            end, step = other, step * 2
        return end

    return edge(turn, lo, True), edge(turn + 1, hi, False)


# -- threshold method ----------------------------------------------------------------------------

def _rising_crossing(x: np.ndarray, k: np.ndarray, level: float, hold: float, start_x: float) -> int | None:
    """Index (into x-sorted arrays) of the first rise through ``level`` after a stretch below it, held for ``hold``."""
    above = k > level
    below_seen = np.maximum.accumulate(~above)  # a sample below the level has been seen
    rises = np.flatnonzero(above[1:] & ~above[:-1]) + 1
    for j in rises:
        if x[j] < start_x or not below_seen[j - 1]:
            continue
        end = int(np.searchsorted(x, x[j] + hold, side="left"))
        if end < k.size and np.all(above[j:end]):
            return int(j)
    return None


def detect_contact(force: ArrayLike, position: ArrayLike, interval: float = 0.2e-3, *,
                   threshold: float = CONTACT_THRESHOLD, hold: float = CONTACT_HOLD,
                   direction: BranchDirection = BranchDirection.CLAMPING) -> float | None:
    """Slider position where eq 21 on one branch first rises through ``threshold`` (thesis III.E) [m].

    Eq 21 on ``interval``; the rise must follow a stretch below the level (so the stiffening of
    the free gripper towards the open end does not count) and hold over ``hold`` of travel.
    Returns X at the estimate's own sample, or None when the branch never rises through it.
    """
    res = drive_stiffness(force, position, interval, direction=direction)
    order = np.argsort(res.x, kind="stable")
    j = _rising_crossing(res.x[order], res.k[order], threshold, hold, -math.inf)
    return None if j is None else float(res.x[order][j])


#: one onset of one branch: (pose, x [m], statistical 1-sigma [m], systematic 1-sigma [m]); the
#: systematic part repeats pass to pass and is not averaged down over a log's passes (_combine)
_Found = tuple[Pose, float, float, float]


def _threshold_path(f: np.ndarray, x: np.ndarray, direction: BranchDirection, interval: float, *,
                    full_only: bool = False, levels: tuple[float, float] = (CONTACT_THRESHOLD, FULL_CONTACT_THRESHOLD),
                    ) -> tuple[list[_Found], list[TransitionRegion]]:
    order = np.argsort(x, kind="stable")
    xs, fs = x[order], f[order]
    # eq 21 on the X-sorted path (its endpoints are first passages of X, so sorting is its own branch)
    res = drive_stiffness(fs, xs, interval, direction=BranchDirection.CLAMPING)
    xk, kk = res.x, res.k
    # a crossing somewhere inside the interval: the same kink crosses at the same place on every
    # pass, so this 1-sigma is systematic (not averaged over passes); the statistical part is the
    # passes' spread (_combine)
    sigma = interval / math.sqrt(12.0)
    found: list[_Found] = []
    half_level, full_level = levels
    # the open end of the path (turning point, slow travel) holds no contact: skip one interval of it
    if full_only:  # a branch that started in half contact
        j2 = _rising_crossing(xk, kk, full_level, CONTACT_HOLD, float(xs[0]) + interval)
        return ([] if j2 is None else [(Pose.FULL_CONTACT, float(xk[j2]), 0.0, sigma)]), []
    j = _rising_crossing(xk, kk, half_level, CONTACT_HOLD, float(xs[0]) + interval)
    if j is not None:
        found.append((Pose.HALF_CONTACT, float(xk[j]), 0.0, sigma))
        j2 = _rising_crossing(xk, kk, full_level, CONTACT_HOLD, float(xk[j]))
        if j2 is not None:
            found.append((Pose.FULL_CONTACT, float(xk[j2]), 0.0, sigma))
    return found, []


# -- breakpoint method ---------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class _Bins:
    u: np.ndarray  # bin mean position, scaled to [0, 1]
    y: np.ndarray  # bin mean force [N]
    w: np.ndarray  # samples per bin
    x0: float  # origin [m]
    scale: float  # [m] per unit of u


def _bin_path(f: np.ndarray, x: np.ndarray, step: float) -> _Bins:
    w, sx, sf, x0 = bin_on_grid(x, f, step)
    keep = w > 0
    scale = max(float(np.max(x) - x0), step)
    return _Bins(u=sx[keep] / w[keep] / scale, y=sf[keep] / w[keep], w=w[keep], x0=x0, scale=scale)


def _half_bins(window: float, step: float = BIN_STEP) -> int:
    """Bins on each side of a kink that the slope scan and the hinge profile compare over [-]: ``window``
    on a grid of ``step``, and never fewer than twice :data:`MIN_SEGMENT_BINS`."""
    return max(int(round(window / step)), 2 * MIN_SEGMENT_BINS)


#: polynomial degree of the smooth part of the local hinge model [-]: within +-window a straight
#: line plus the hinge describes F^ (the pose's stiffness changes little over 0.2 mm)
POLY_DEGREE = 1
#: a slope increase counts as a contact candidate above this many robust standard deviations of
#: the slope-increase scan along the path [-] (a significance level, not a stiffness level)
SIGNIFICANCE_Z = 6.0
#: least 1-sigma of a full-contact onset that :func:`lock_on_force` could not refine [m]: on F^(X)
#: the hinge fit of a lock sat 15-35 um off on a quarter of the locks (20 twin seeds, 90-95 mm;
#: the closed side holds too few displacement bins), and two releasing locks of 92 mm, kept there
#: because F^ dips before the lift-off, were 21 um off with the profile's 1.4 um
UNREFINED_LOCK_SIGMA = 20e-6
#: systematic 1-sigma of a breakpoint onset [m], added in quadrature to the profile's statistical
#: one and never averaged over a log's passes (it repeats pass to pass): the detector's own offset
#: from the first touch on the twin's noise-free true F and true X, where no noise is left to
#: profile, is 5.9 um rms (60 onsets, seeds 0-5, 88-94 mm, both paths, half and full contact;
#: 5.5 um mean late on half contacts: the drive force keeps the free slope for the first
#: micrometres after the touch; ``python benchmarks/onset_systematic.py``)
ONSET_SYSTEMATIC_SIGMA = 6e-6
#: a lock is refined on X(F^) only when F^'s straight line over the ``window`` of approach rises by more
#: than this many times F^'s residual scatter about it [-]: below, F^ does not order the approach's
#: samples in X and the X(F^) grid is noise (the synthetic flat approach of tests/estimation/test_pose.py).
#: The rise is the line's own (its slope times the window), not the breakpoint's local stiffness before
#: the kink: that one the encoder's ripple swings (module notes, "The locks")
LOCK_APPROACH_RISE = 2.0
#: half-width of the neighbourhood whose spread of delta a candidate must also stand above, in
#: windows (``interval``) [-]: 5 windows (1 mm at 0.2 mm) hold four periods of the encoder's
#: slowest line (0.25 mm) yet stay inside a pose (the second finger's contact, 0.7-0.8 mm away,
#: fills under a fifth of it, which the median absolute deviation ignores)
LOCAL_SPAN_WINDOWS = 5
#: the second finger's touch sought on F^ less its periodic error (:func:`_second_touch`) must add at
#: least this share of the first touch's slope increase [-]: the fingers are mirror images, so each
#: proximal contact stiffens the drive about alike (the twin: 0.8-1.0 of the first's, seeds 0-5,
#: 85-94 mm, both paths); half leaves room for a rig's print asymmetry and the disk's placement,
#: and keeps out the few-N/m kinks of the free gripper's own stiffening
SECOND_TOUCH_RISE_SHARE = 0.5
#: reach of the periodic fit about a first touch whose ripple shift is read (:func:`ripple_shift`), in the
#: periodic fit's sliding windows [-]: the kink's own windows misfit and borrow their sinusoids from the
#: fitted windows beside them (sensgrip.estimation.periodic_error), which must lie inside the reach
#: (2 windows: 2 mm at 0.2 mm.  A whole-branch fit, ``--reach 100``, put 98 % / 95 % of the stress twin's
#: 80 half-contact onsets within 2 sigma against this reach's 98 % / 100 %, and cost +8 ms per 1.5-period
#: log against +5 ms; ``python benchmarks/onset_ripple.py --first-seed 20 --seeds 10``)
RIPPLE_REACH_FIT_WINDOWS = 2.0
#: when F^ less its periodic error shows no second touch at the detector's window, it is sought again over
#: this many windows [-] (:func:`_second_touch`): on the smallest disks the half-contact slope drifts as
#: the finger rolls on the disk (85 mm: up and down by ~50 N/m over 0.7 mm), and over 0.2 mm either side
#: the second finger's kink does not stand above that drift.  Over 0.4 mm it does: default twin, seeds
#: 0-19, 85 mm clamping passes, found on 20 of 20 (was 3), |error| 16 um median, worst 95 um, all within
#: the stated 2 sigma (``python benchmarks/second_touch.py``).  Only when the detector's own window finds
#: none, so every second touch found before stays where it was.
SECOND_TOUCH_WIDE_WINDOWS = 2.0
#: ... and be located within this share of the window [-]: a kink whose profile's 1-sigma spans half
#: the window or more has no place (on the twin such profiles sit at ~0.74 of the window: a bump the
#: periodic removal left, 0.1-0.25 mm from any touch), while the second touches found this way carry
#: 2-75 um at a 0.2 mm window
SECOND_TOUCH_MAX_SIGMA = 0.5


def _hinge_profile(u: np.ndarray, y: np.ndarray, w: np.ndarray, lo: int, hi: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """RSS of ``polynomial + delta (u - c)+`` on bins lo..hi-1 for every candidate c = u[b] in the segment.

    Returns (candidate bin indices, RSS per candidate, delta per candidate, the coefficients
    (polynomial..., delta) per candidate, zeros where there is no fit): :func:`_hinge_profiles`
    of the one segment.
    """
    return _hinge_profiles(u, y, w, [(lo, hi)])[0]


def _hinge_profiles(u: np.ndarray, y: np.ndarray, w: np.ndarray, segments: list[tuple[int, int]]
                    ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """:func:`_hinge_profile` of several segments ``(lo, hi)`` of one path, all in one pass.

    All normal-equation entries come from suffix sums, so the cost is O(n).  The segments are the
    rows of zero-weight-padded arrays (a path's candidates are searched in a few segments of about
    two windows each: one pass of some 30 small numpy calls over them instead of one per segment;
    the breakpoint search per branch ~15 % faster).  The polynomial's block ``A`` of the normal
    equations is shared by a segment's candidates, so each (d + 2) x (d + 2) system is solved by its
    Schur complement: one solve of ``A`` for the polynomial's right-hand side ``t`` and every
    candidate's hinge column ``b``, then ``s = m_hh - b^T A^-1 b``, ``delta = (r_h - b^T A^-1 t) / s``
    and ``RSS = y^T W y - t^T A^-1 t - delta (r_h - b^T A^-1 t)``: the least-squares solution of
    the whole system, to round-off.
    """
    d = POLY_DEGREE
    q = d + 1
    los = np.array([lo for lo, _ in segments], dtype=np.intp)
    sizes = np.array([hi - lo for lo, hi in segments], dtype=np.intp)
    width = int(sizes.max())
    pos = np.arange(width)
    if len(segments) == 1:  # (one segment, the lock's and the lift-off's: its slices, no padding)
        lo, hi = segments[0]
        ws, us, ys = w[None, lo:hi], u[None, lo:hi], y[None, lo:hi]
    else:
        inside = pos < sizes[:, None]  # (segments, width): the padding has zero weight
        at = np.where(inside, los[:, None] + pos, 0)
        ws, us, ys = np.where(inside, w[at], 0.0), u[at], y[at]
    # the weighted moments as the rows of one array: w u^k (k = 0..2d), then w y u^k (k < q), so
    # that their sums and suffix sums are one reduction each (the padding at a row's end adds zeros
    # first: the same suffix sums as on the segment alone)
    rows = np.empty((2 * d + 1 + q, len(segments), width))
    for k in range(2 * d + 1):
        np.multiply(ws, us**k, out=rows[k])
    np.multiply(ws, ys, out=rows[2 * d + 1])
    for k in range(1, q):
        np.multiply(rows[2 * d + 1], us**k, out=rows[2 * d + 1 + k])
    totals = rows.sum(axis=2)
    tot, ttot = totals[:2 * d + 1], totals[2 * d + 1:].T  # (moments, segments), (segments, q)
    yy = np.sum(rows[2 * d + 1] * ys, axis=1)
    suffixes = np.cumsum(rows[:, :, ::-1], axis=2)[:, :, ::-1]
    suffix = suffixes[:q + 1]  # of w u^k, k = 0..q
    tsuf = suffixes[2 * d + 1:2 * d + 3]  # of w y, w y u
    c = us
    # per candidate: the hinge column's cross terms sum w (u - c)+ u^k over the bins beyond c (k < q),
    # its own sum w (u - c)+^2, and its right-hand side sum w y (u - c)+
    solve_rhs = np.empty((len(segments), q, 1 + width))
    solve_rhs[:, :, 0] = ttot
    cross = solve_rhs[:, :, 1:]  # (segments, q, width)
    for k in range(q):
        np.subtract(suffix[k + 1], c * suffix[k], out=cross[:, k])
    own = suffix[2] - 2.0 * c * suffix[1] + c * c * suffix[0]
    hinge_rhs = tsuf[1] - c * tsuf[0]
    ok = (pos >= MIN_SEGMENT_BINS) & (pos < sizes[:, None] - MIN_SEGMENT_BINS) & (suffix[0] > 0)
    if q == 2:
        # the straight line's 2 x 2 block by its adjugate (numpy.linalg.solve's call costs more than
        # the whole profile of a segment); a singular block leaves its segment without a fit
        det = tot[0] * tot[2] - tot[1] * tot[1]
        regular = det != 0.0
        ok &= regular[:, None]
        inv_det = np.divide(1.0, det, out=np.zeros_like(det), where=regular)[:, None]
        solved = np.empty_like(solve_rhs)
        solved[:, 0] = (tot[2][:, None] * solve_rhs[:, 0] - tot[1][:, None] * solve_rhs[:, 1]) * inv_det
        solved[:, 1] = (tot[0][:, None] * solve_rhs[:, 1] - tot[1][:, None] * solve_rhs[:, 0]) * inv_det
    else:
        base = np.empty((len(segments), q, q))
        for i in range(q):
            for j in range(q):
                base[:, i, j] = tot[i + j]
        try:
            solved = np.linalg.solve(base, solve_rhs)  # A^-1 [t, b...]
        except np.linalg.LinAlgError:
            if len(segments) > 1:  # the segment whose A is singular alone gets no fit, as on its own
                return [_hinge_profiles(u, y, w, [seg])[0] for seg in segments]
            ok[:] = False
            solved = np.zeros_like(solve_rhs)
    free, gain = solved[:, :, 0], solved[:, :, 1:]  # A^-1 t (segments, q); A^-1 b (segments, q, width)
    schur = own - np.einsum("skj,skj->sj", cross, gain)
    # a singular system (s = 0) leaves its segment without a fit, as the batched solve of the whole
    # systems refused one
    ok &= ~np.any(ok & (schur == 0.0), axis=1)[:, None]
    excess = hinge_rhs - np.einsum("sk,skj->sj", free, cross)  # r_h - b^T A^-1 t
    step = np.divide(excess, schur, out=np.zeros_like(schur), where=ok)
    rss = np.where(ok, yy[:, None] - np.einsum("sk,sk->s", free, ttot)[:, None] - step * excess, np.inf)
    coef = np.empty((len(segments), width, q + 1))
    coef[:, :, :q] = np.where(ok[:, None, :], free[:, :, None] - gain * step[:, None, :], 0.0).transpose(0, 2, 1)
    coef[:, :, q] = step
    out = []
    for n_seg, (lo, hi) in enumerate(segments):
        a, b = MIN_SEGMENT_BINS, max(hi - lo - MIN_SEGMENT_BINS, MIN_SEGMENT_BINS)  # the candidates
        out.append((np.arange(lo + a, lo + b), rss[n_seg, a:b], step[n_seg, a:b], coef[n_seg, a:b]))
    return out


def _hinge_design(b: _Bins, lo: int, hi: int, c: float) -> np.ndarray:
    """The hinge's columns u^0..u^d, (u - c)+ on bins lo..hi-1."""
    us = b.u[lo:hi]
    return np.column_stack([us**k for k in range(POLY_DEGREE + 1)] + [np.maximum(us - c, 0.0)])


def _hinge_fit(b: _Bins, lo: int, hi: int, c: float) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients (polynomial..., delta) and weighted residuals of the hinge at c on bins lo..hi-1."""
    a = _hinge_design(b, lo, hi, c)
    sw = np.sqrt(b.w[lo:hi])
    beta, *_ = np.linalg.lstsq(a * sw[:, None], b.y[lo:hi] * sw, rcond=None)
    return beta, (b.y[lo:hi] - a @ beta) * sw


def _hinge_residuals(b: _Bins, lo: int, hi: int, c: float, beta: np.ndarray) -> np.ndarray:
    """Weighted residuals of the hinge at c with coefficients ``beta`` on bins lo..hi-1."""
    return (b.y[lo:hi] - _hinge_design(b, lo, hi, c) @ beta) * np.sqrt(b.w[lo:hi])


def _prefix(v: np.ndarray) -> np.ndarray:
    out = np.empty(v.size + 1)
    out[0] = 0.0
    np.cumsum(v, out=out[1:])
    return out


def _kink_scan(b: _Bins, half_bins: int, short_closed_side: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Slope increase at every bin from two one-sided straight lines over ``half_bins`` each.

    Returns (delta [N per unit u], slope on the left, slope on the right), one per bin; the
    windows are clipped at the ends of the path, and a side with fewer than
    :data:`MIN_SEGMENT_BINS` bins gives delta = 0.  All sums come from prefix sums: O(n).
    """
    n = b.u.size
    sums = [_prefix(b.w), _prefix(b.w * b.u), _prefix(b.w * b.u**2), _prefix(b.w * b.y), _prefix(b.w * b.u * b.y)]
    idx = np.arange(n)
    at = [q[:n] for q in sums]  # the prefix sums at each bin: views, not gathers

    def slope(lo: list[np.ndarray], hi: list[np.ndarray], bins: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # the line over the bins between the prefix sums lo and hi, ``bins`` of them
        s0, s1, s2, t0, t1 = (q_hi - q_lo for q_lo, q_hi in zip(lo, hi, strict=True))
        sxx = s2 - s1 * s1 / np.where(s0 > 0, s0, 1.0)
        sxy = t1 - s1 * t0 / np.where(s0 > 0, s0, 1.0)
        ok = (bins >= MIN_SEGMENT_BINS) & (sxx > 0)
        return np.where(ok, sxy / np.where(ok, sxx, 1.0), 0.0), ok

    # the windows idx - half_bins .. idx (left) and idx .. idx + half_bins (right), clipped at the ends
    back, ahead = np.maximum(idx - half_bins, 0), np.minimum(idx + half_bins, n)
    left, ok_l = slope([q[back] for q in sums], at, idx - back)
    right, ok_r = slope(at, [q[ahead] for q in sums], ahead - idx)
    # the open side must hold a whole window: a contact is seen coming from the open gripper, and
    # the turning point at the open end of a path (slow travel, stage dynamics) is no contact; the
    # closed side may be short, because in full contact the slider hardly moves any more
    ok = ok_l & ok_r & (idx >= half_bins)
    if not short_closed_side:  # the path was cut by the end of the log, not stopped by a contact
        ok &= idx <= n - half_bins
    return np.where(ok, right - left, 0.0), left, right


def _candidates(delta: np.ndarray, half_bins: int) -> list[int]:
    """Bins of significant slope increases: local maxima of delta above SIGNIFICANCE_Z robust sigmas."""
    nz = delta[delta != 0.0]
    if nz.size < 3:
        return []
    noise = robust_sigma(nz)
    if noise <= 0.0:
        noise = float(np.std(nz)) or 1.0
    level = SIGNIFICANCE_Z * noise
    out: list[int] = []
    # largest first; only the bins above the level are walked (the sorted order puts them first)
    order = np.argsort(-delta)[:int(np.count_nonzero(delta > level))].tolist()
    taken = np.zeros(delta.size, dtype=bool)
    span = LOCAL_SPAN_WINDOWS * half_bins

    def stands_alone(j: int) -> bool:
        # the neighbourhood's own spread, the candidate's window (its kink's scan response) left out,
        # and so are the windows of the kinks already taken (a contact is not ripple; an 88 mm grasp's
        # second finger touches 0.76 mm after the first, whose response had raised this level above
        # the second touch's own slope increase)
        lo_n, hi_n = max(j - span, 0), j + span + 1
        keep = (delta[lo_n:hi_n] != 0.0) & ~taken[lo_n:hi_n]
        keep[max(j - half_bins, 0) - lo_n:j + half_bins + 1 - lo_n] = False
        near = delta[lo_n:hi_n][keep]
        if near.size < 3 or delta[j] > SIGNIFICANCE_Z * robust_sigma(near):
            return True
        # two contacts that shout each other down: the neighbourhood's loudest bin outside the
        # candidate's window, when it lies further into contact and is itself above the path's level,
        # is a later kink's response (the other finger's touch, the path's closed end), whose window
        # is left out too (one, the strongest: a ripple's neighbourhood holds many such peaks and
        # stays loud).  Seed 8's 85 mm clamping touch (slope increase 1.74 against a local level of
        # 1.85) had the second finger's, 0.76 mm later, in its neighbourhood, and that one the loud
        # turning point at the path's closed end in its own, so neither was taken first and the grasp
        # had no clamping onset, no diameter (tests/estimation/test_pose_second_touch.py).  Never an
        # earlier one, and not at all with a bump above the path's level before the candidate: that
        # bump may be the first touch the local level could not confirm, and the candidate then the
        # second finger's (a monitor's 85 mm branch read that way reported the diameter 2 mm small at
        # 16 sigma; tests/online/test_monitor_refine.py)
        before = keep[:max(j - half_bins, lo_n) - lo_n]
        if np.any(delta[lo_n:lo_n + before.size][before] > level):
            return False
        masked = keep.copy()
        masked[:j + half_bins + 1 - lo_n] = False
        if not masked.any():
            return False
        r = int(np.argmax(np.where(masked, delta[lo_n:hi_n], -np.inf))) + lo_n
        if delta[r] <= level:
            return False
        keep[max(r - half_bins, lo_n) - lo_n:min(r + half_bins + 1, hi_n) - lo_n] = False
        near = delta[lo_n:hi_n][keep]
        return near.size < 3 or delta[j] > SIGNIFICANCE_Z * robust_sigma(near)

    # taken largest first; once a kink is taken, the larger ones it had outshouted are asked again,
    # with its window left out of their neighbourhood: the other way round from the 88 mm case, a
    # robot's 92 mm grasp lost its first touch (slope increase 2.54 against a local level of 2.58)
    # to the second finger's, smaller, 0.75 mm later, and its diameter came out 1.6 mm small at
    # 5 sigma.  A ripple's neighbourhood stays loud whatever contacts are taken, so none is let in
    rejected: list[int] = []
    for j in order:
        if len(out) >= MAX_BREAKPOINTS:
            break
        if taken[j]:
            continue
        if not stands_alone(j):
            rejected.append(j)
            continue
        out.append(int(j))
        taken[max(j - half_bins, 0):j + half_bins + 1] = True
        again = True
        while again and rejected and len(out) < MAX_BREAKPOINTS:
            again = False
            for r in rejected:
                if not taken[r] and stands_alone(r):
                    out.append(int(r))
                    taken[max(r - half_bins, 0):r + half_bins + 1] = True
                    rejected.remove(r)
                    again = True
                    break
    return sorted(out)


def _refine(b: _Bins, lo: int, hi: int,
            profile: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
            ) -> tuple[float, float, float, float, float, np.ndarray]:
    """Profile the hinge between neighbours lo..hi: (u at min, 1-sigma in u, delta, slope before, slope
    after, the best hinge's coefficients (polynomial..., delta)); ``profile`` the segment's
    :func:`_hinge_profile` when already formed (:func:`_hinge_profiles` of a path's segments)."""
    cand, prof, delta, coefs = _hinge_profile(b.u, b.y, b.w, lo, hi) if profile is None else profile
    j = int(np.argmin(prof))
    rss_min = float(prof[j])
    n_bins = hi - lo
    dof = max(n_bins - (POLY_DEGREE + 3), 1)
    # residuals of the best hinge, for the correlation correction of the variance: its coefficients
    # are the profile's own solution at that candidate (the same least-squares fit; a separate
    # lstsq of the hinge there cost ~40 % of the refinement), unless the profile formed none
    c = b.u[cand[j]]
    if math.isfinite(rss_min):
        beta = coefs[j]
        r = _hinge_residuals(b, lo, hi, float(c), beta)
    else:
        beta, r = _hinge_fit(b, lo, hi, float(c))
    rho = lag1_autocorrelation(r)
    # (noise-free data leave a residual at rounding level, possibly below zero: the minimum itself stays inside)
    var = max(rss_min / dof * (1.0 + rho) / (1.0 - rho), 0.0)
    inside = np.flatnonzero(prof - rss_min <= var)
    u_lo, u_hi = b.u[cand[inside[0]]], b.u[cand[inside[-1]]]
    # the grid resolution is a floor on the uncertainty
    sigma_u = max(0.5 * (u_hi - u_lo), BIN_STEP / b.scale / math.sqrt(12.0))
    slope_before = sum(k * beta[k] * c ** (k - 1) for k in range(1, POLY_DEGREE + 1))
    slope_after = slope_before + beta[-1]
    return float(c), float(sigma_u), float(beta[-1]), float(slope_before), float(slope_after), beta


def path_breakpoints(force: ArrayLike, position: ArrayLike, *, window: float = 0.2e-3, step: float = BIN_STEP,
                     short_closed_side: bool = True) -> tuple[list[tuple[float, float, float, float]], float]:
    """Contact breakpoints of F^(X) on one path (module notes) and the free gripper's stiffness.

    Returns ``([(x [m], 1-sigma [m], stiffness before, after [N/m]), ...], k_free [N/m])``, the
    breakpoints sorted by X; k_free is the median open-side slope before the first candidate
    (NaN when none can be formed).  ``window`` is the travel on each side over which the slopes
    are compared [m].  ``short_closed_side`` lets a breakpoint sit closer than ``window`` to the
    closed end of the path (a full contact stops the slider); pass False when the path was cut
    by the end of the log instead.
    """
    owner = "path_breakpoints"
    f = as_signal(owner, "force", force, "N", min_samples=2)
    x = as_signal(owner, "position", position, "m", min_samples=2)
    require_same_length(owner, force=f, position=x)
    window = require_positive(owner, "window", window, "m")
    b = _bin_path(f, x, require_positive(owner, "step", step, "m"))
    if b.u.size < 4 * MIN_SEGMENT_BINS:
        return [], math.nan
    half_bins = _half_bins(window, step)
    delta, left, _ = _kink_scan(b, half_bins, short_closed_side)
    cands = _candidates(delta, half_bins)
    out = []
    kept: list[int] = []
    # the candidates' segments (those long enough for the hinge), profiled all in one pass
    segments = [(c, max(c - half_bins, 0), min(c + half_bins, b.u.size)) for c in cands]
    segments = [(c, lo, hi) for c, lo, hi in segments if hi - lo >= 2 * MIN_SEGMENT_BINS + 1]
    profiles = _hinge_profiles(b.u, b.y, b.w, [(lo, hi) for _, lo, hi in segments]) if segments else []
    for (c, lo, hi), profile in zip(segments, profiles, strict=True):
        u, su, _, k0, k1, _ = _refine(b, lo, hi, profile)
        # the least-squares location may move within the window; the open side must still hold a
        # whole window after it (module notes: the turning point at the open end is no contact;
        # on one twin log, seed 1, 88 mm, the refinement pulled a candidate 0.12 mm towards the open
        # end, to 0.08 mm from it, and the releasing path's onset came out 7 mm early)
        if u - b.u[0] < half_bins * step / b.scale:
            continue
        # a closed side shorter than a window is a slider stopped by contact, or a turning point of
        # the command: only the first makes the force climb at a near-standing slider, so a short
        # closed side needs a lock's stiffness, FULL_CONTACT_RATIO times the free gripper's (an
        # untouched 84 mm grasp showed a 154 -> 281 N/m kink 0.15 mm before its turning point).
        # The open side's median slope is that reference, not the hinge's own slope before its kink:
        # a lock that rounds over ~0.1 mm (the two fingers lock 20-50 um apart on a compliant disk)
        # drags the refined kink into the rounding, where the slope before it is already 3-8x the
        # half contact's, and a 17 kN/m lock 0.15 mm before the turn was refused as a turning point
        # (default twin seed 35, 94 mm: k 1828 -> 17649 N/m refined, the half contact's 530)
        k_open = median(left[half_bins:c]) if c > half_bins else k0
        if (b.u[-1] - u) * b.scale < window and k1 <= FULL_CONTACT_RATIO * k_open:
            continue
        if k1 > k0:
            out.append((b.x0 + u * b.scale, su * b.scale, k0 / b.scale, k1 / b.scale))
            kept.append(c)
    # free-gripper stiffness: median of the open-side slopes before the first contact
    first = kept[0] if kept else b.u.size
    open_side = left[half_bins:first]
    k_free = median(open_side) / b.scale if open_side.size else math.nan
    return out, k_free


def lock_on_force(force: ArrayLike, position: ArrayLike, breakpoint: tuple[float, float, float, float], *,
                  window: float = 0.2e-3) -> tuple[float, float, float, float]:
    """The full-contact onset of one path located on X(F^) instead of F^(X) (module notes).

    ``breakpoint`` is the lock as :func:`path_breakpoints` found it, ``(x [m], 1-sigma [m],
    stiffness before, after [N/m])``; the result has the same form with x and its 1-sigma
    located on the kink of X as a function of F^.  Why: once the distal phalanx locks, the
    slider hardly moves while F^ keeps rising (the twin: 10-20 um of travel for 1 N), so on F^(X)
    the closed side holds a few displacement bins, too few for the hinge fit, which then sits
    at least :data:`MIN_SEGMENT_BINS` bins short of the lock (on 20 twin seeds, 90-95 mm disks,
    the lock came out 15-35 um early or late; the encoder's coil-field error, which moves the
    reading by micrometres while the current rises at a standing slider, adds to the scatter).
    On X(F^) both sides hold as many bins as the fit wants: F^ is binned on a grid of
    ``BIN_STEP`` times the approach's own stiffness, the slope of F^'s straight line over the
    window before the first location (one bin is then one displacement bin of the approach; the
    breakpoint's stiffness before the kink is the hinge fit's local slope, which the encoder's
    ripple swings, and is only passed through), the hinge ``X = a + b F + delta (F - F_k)+`` is
    profiled from ``window`` of approach before the first location to ``window / BIN_STEP`` bins
    beyond it, and the onset is the line's X at ``F_k``, with the profile's 1-sigma in F times the
    approach's dX/dF (never below ``BIN_STEP / sqrt(12)``).

    The first location is kept when F^'s line over the approach does not rise by more than
    :data:`LOCK_APPROACH_RISE` times F^'s scatter about it (no grid for F^), when the refined one
    is not a lock (X(F^) must flatten, ``delta < 0``) or when it lies farther than ``window`` from
    the first; its 1-sigma is then at least :data:`UNREFINED_LOCK_SIGMA`, the known error of a
    lock located on F^(X) (it kept the profile's 1.4 um grid floor where it was 21 um off).  Neither
    1-sigma holds the detector's systematic offset (:data:`ONSET_SYSTEMATIC_SIGMA`), which
    :func:`detect_contact_onsets` adds.
    """
    owner = "lock_on_force"
    f = as_signal(owner, "force", force, "N", min_samples=2)
    x = as_signal(owner, "position", position, "m", min_samples=2)
    require_same_length(owner, force=f, position=x)
    window = require_positive(owner, "window", window, "m")
    if len(breakpoint) != 4 or not all(math.isfinite(float(v)) for v in breakpoint):
        raise InputError(f"{owner}: breakpoint must be 4 finite numbers (x [m], sigma [m], stiffness before, "
                         f"after [N/m]) as path_breakpoints gives them, got {breakpoint!r}")
    x_b, s_b, k_before, k_after = (float(v) for v in breakpoint)
    x_lock, sigma, refined = _lock_on_force(f, x, x_b, s_b, window)
    return x_lock, (sigma if refined else max(sigma, UNREFINED_LOCK_SIGMA)), k_before, k_after


def _approach_slope(f: np.ndarray, x: np.ndarray, x_b: float, window: float) -> float | None:
    """The approach's own stiffness before a lock at ``x_b`` [N/m]: the slope of F^'s straight line over
    the samples from ``window`` before the lock to MIN_SEGMENT_BINS bins short of it (clear of a location
    a few bins off); None when F^ does not rise over that window by more than LOCK_APPROACH_RISE times
    its scatter about the line, or too few samples hold it.

    The line over the whole window, not the breakpoint's stiffness before the kink: that one is the
    hinge fit's local slope, which the encoder's periodic error swings over a 0.125 mm line (twin
    releasing 92 mm locks, tests/estimation/test_pose_twin_lock.py: -2960 N/m on a ~500 N/m approach,
    whose refusal left the lock 20 um early; +150 N/m, whose grid of F^ too fine to reach past the
    lock put it on the ripple, 50 um early; module notes, "The locks")."""
    m = (x >= x_b - window) & (x <= x_b - MIN_SEGMENT_BINS * BIN_STEP)
    if np.count_nonzero(m) < 3:
        return None
    xm, fm = x[m], f[m]
    xc = xm - xm.mean()
    sxx = float(xc @ xc)
    if sxx <= 0.0:
        return None
    slope = float(xc @ fm) / sxx
    resid = fm - fm.mean() - slope * xc
    return slope if slope * window > LOCK_APPROACH_RISE * float(np.std(resid)) else None


def _lock_on_force(f: np.ndarray, x: np.ndarray, x_b: float, s_b: float, window: float) -> tuple[float, float, bool]:
    """:func:`lock_on_force` on validated arrays: (x [m], statistical 1-sigma [m], refined)."""
    sel = x >= x_b - window
    # too few samples, or F^ too flat over the approach to grid it (module notes)
    k_approach = _approach_slope(f, x, x_b, window) if np.count_nonzero(sel) >= 4 * MIN_SEGMENT_BINS else None
    if k_approach is None:
        return x_b, s_b, False
    step_f = BIN_STEP * k_approach  # [N] one bin of the approach's displacement grid
    b = _bin_path(x[sel], f[sel], step_f)  # coordinate F^ (u), value X (y)
    half_bins = _half_bins(window)
    # from a window of approach before the first location (its X; the first bins) to half_bins
    # beyond the F bin where X first reaches it: a first location late by dX lies dX k_after /
    # step_f bins beyond the lock on this grid, and the profile needs the lock inside its range
    j_b = int(np.searchsorted(np.maximum.accumulate(b.y), x_b))
    lo, hi = 0, min(j_b + half_bins, b.u.size)
    if hi - lo < 2 * MIN_SEGMENT_BINS + 1:
        return x_b, s_b, False
    c, su, delta, dxdu, _, beta = _refine(b, lo, hi)
    x_lock = float(beta[0] + beta[1] * c)
    if not (delta < 0.0 and dxdu > 0.0 and abs(x_lock - x_b) <= window):
        return x_b, s_b, False
    return x_lock, float(max(dxdu * su, BIN_STEP / math.sqrt(12.0))), True


def _breakpoint_path(f: np.ndarray, x: np.ndarray, path: Path, window: float, cut_by_log_end: bool,
                     k_free_known: float | None = None, seek_second_touch: bool = True
                     ) -> tuple[list[_Found], list[TransitionRegion], float]:
    """Onsets and regions of one branch; with ``k_free_known`` the branch started part-way in
    contact (after the path's half-contact onset), and only its full-contact onset is sought.

    Each onset carries the profile's statistical 1-sigma and a systematic one: the detector's own
    offset, :data:`ONSET_SYSTEMATIC_SIGMA`, or :data:`UNREFINED_LOCK_SIGMA` for a lock that
    :func:`lock_on_force` could not refine (the known error of a lock located on F^(X))."""
    contacts, k_free = path_breakpoints(f, x, window=window, short_closed_side=not cut_by_log_end)

    def lock(bp: tuple[float, float, float, float]) -> _Found:
        x_lock, sigma, refined = _lock_on_force(f, x, bp[0], bp[1], window)
        return Pose.FULL_CONTACT, x_lock, sigma, ONSET_SYSTEMATIC_SIGMA if refined else UNREFINED_LOCK_SIGMA

    if k_free_known is not None:
        full = next((bp for bp in contacts if bp[3] > FULL_CONTACT_RATIO * k_free_known), None)
        return ([] if full is None else [lock(full)]), [], k_free_known
    if not contacts:
        return [], [], k_free
    first = contacts[0]
    if not math.isfinite(k_free) or k_free <= 0.0:
        k_free = max(first[2], 1e-9)
    if first[3] > FULL_CONTACT_RATIO * k_free:
        # the first kink a branch shows is a lock: the half contact before it was not seen.  Releasing: a fast
        # release leaves the half contact in a few hundred samples (a robot's 95 mm grasp named its lock's
        # lift-off the half-contact onset, 2 mm above the proximal one), and detect_contact_onsets seeks the
        # lift-off near the clamping onset.  Clamping: a closing too fast for the first touch to stand out of
        # the scan (the twin's 94 mm grasp at 1.5 rad/s, ~7 mm/s, seeds 9 and 10: the lock at 3.6 mm named the
        # first touch, 2.4 mm late, and the model read an 88.8 mm disk), or a pass that started in contact; a
        # note says so (detect_contact_onsets).  The lock alone, either way
        return [lock(first)], [], k_free
    found: list[_Found] = [(Pose.HALF_CONTACT, first[0], first[1], ONSET_SYSTEMATIC_SIGMA)]
    regions: list[TransitionRegion] = []
    j_full = next((j for j, bp in enumerate(contacts) if j > 0 and bp[3] > FULL_CONTACT_RATIO * k_free), None)
    # the lock located on X(F^) (lock_on_force); the other breakpoints are named by their order
    full = None if j_full is None else lock(contacts[j_full])
    half_rest = contacts[1:] if j_full is None else contacts[1:j_full]
    # a kink within one window past the first lies in the first's own response (its profile spans the window
    # either side), as _second_touch holds its finds: no second touch (a robot's fast release, its window
    # widened to 0.5-0.7 mm, read the second finger's lift-off 0.04 mm above the first's at a 0.2 mm sigma,
    # 0.62 mm short; 85 mm, benchmarks/second_touch.py --controller-speed-mm-s 2)
    half_rest = [bp for bp in half_rest if bp[0] > first[0] + window]
    if not half_rest and seek_second_touch:
        second = _second_touch(f, x, window, first, None if j_full is None else contacts[j_full][0], k_free,
                               cut_by_log_end)
        half_rest = [] if second is None else [second]
    if half_rest:
        regions.append(TransitionRegion(Pose.HALF_CONTACT, path, first[0], half_rest[0][0], half_rest[0][1]))
    if full is not None:
        found.append(full)
        after = [bp for bp in contacts[j_full + 1:] if bp[0] > full[1]]
        if after:
            regions.append(TransitionRegion(Pose.FULL_CONTACT, path, full[1], after[0][0], after[0][1]))
    return found, regions, k_free


def _second_touch(f: np.ndarray, x: np.ndarray, window: float, first: tuple[float, float, float, float],
                  x_lock: float | None, k_free: float,
                  cut_by_log_end: bool) -> tuple[float, float, float, float] | None:
    """The second finger's touch (the end of transition region I) sought on F^ less its position-periodic
    error, for a branch whose F^ itself showed none between the first touch and the lock; or None.

    Why: in half contact the encoder's periodic error (its amplitude follows the current, its weight
    the stiffness; sensgrip.estimation.periodic_error) swings the slope scan by a third to a half of
    the second touch's own increase, so the local level of :func:`_candidates` refuses it (85-86 mm
    grasps: 38 of 40 twin clamping passes showed no second touch, though the other finger touched
    0.8 mm on and 1-1.4 mm before the turn; ``python benchmarks/second_touch.py``).  The first touch
    stands on the quiet free path and is kept as found; only the second is sought again, on the
    branch with that error removed as the local stiffness removes it
    (:func:`~sensgrip.estimation.local_stiffness.without_periodic_error`).  A kink found
    there is taken when it lies more than a window past the first touch (the first's own response)
    and before the lock, stays below the lock's stiffness, adds at least
    :data:`SECOND_TOUCH_RISE_SHARE` of the first touch's slope increase and is located to better than
    :data:`SECOND_TOUCH_MAX_SIGMA` of the window.  Where the detector's window finds none, the search
    runs once more over :data:`SECOND_TOUCH_WIDE_WINDOWS` windows with the same rules in that window
    (85 mm grasps: the half-contact slope's drift hides the kink at 0.2 mm).  (The removal was not
    made the detector's input for every kink: with the ripple gone, the free gripper's few-N/m
    stiffening as it opens stood above the path's level and became a first touch 4-6 mm early on 6 of
    134 twin passes probed, seeds 0-5, 85-94 mm.)
    """
    g = without_periodic_error(f, x, window)
    if np.array_equal(g, f):  # no periodic line found: the scan above was already on this force
        return None
    rise = first[3] - first[2]
    # the detector's window first; a wider one only where it finds none (SECOND_TOUCH_WIDE_WINDOWS)
    for scan in (window, SECOND_TOUCH_WIDE_WINDOWS * window):
        found, _ = path_breakpoints(g, x, window=scan, short_closed_side=not cut_by_log_end)
        for bp in found:
            if bp[0] <= first[0] + scan or (x_lock is not None and bp[0] >= x_lock):
                continue
            if bp[3] > FULL_CONTACT_RATIO * k_free or bp[1] >= SECOND_TOUCH_MAX_SIGMA * scan:
                continue
            if bp[3] - bp[2] >= SECOND_TOUCH_RISE_SHARE * rise:
                return bp[0], max(bp[1], _profile_sigma(f, x, bp[0], scan)), bp[2], bp[3]
    return None


def _local_kink(f: np.ndarray, x: np.ndarray, x_b: float, window: float) -> tuple[float, float] | None:
    """The hinge profile of ``f`` over ``window`` either side of ``x_b``: (X at its minimum [m], its
    statistical 1-sigma [m]), or None when the stretch there is too short to profile."""
    b = _bin_path(f, x, BIN_STEP)
    half = _half_bins(window)
    c = int(np.searchsorted(b.u, (x_b - b.x0) / b.scale))
    lo, hi = max(c - half, 0), min(c + half, b.u.size)
    if hi - lo < 2 * MIN_SEGMENT_BINS + 1:
        return None
    u, su = _refine(b, lo, hi)[:2]
    return b.x0 + u * b.scale, su * b.scale


def _profile_sigma(f: np.ndarray, x: np.ndarray, x_b: float, window: float) -> float:
    """The statistical 1-sigma the hinge profile of F^ itself gives a kink at ``x_b`` [m] (0 when the
    window there is too short to profile).

    :func:`_second_touch` finds and places the touch on F^ less its periodic error, whose residual is
    small; that profile does not see how well the removal did over the kink (on the twin's 85 mm seed 8
    a touch so placed was 95 um late at a stated 23 um).  The profile of the force as measured holds the
    ripple as correlated noise, as every other onset's sigma does, so the larger of the two is stated.
    """
    found = _local_kink(f, x, x_b, window)
    return 0.0 if found is None else found[1]


def ripple_shift(force: ArrayLike, position: ArrayLike, x_onset: float, *, window: float = 0.2e-3) -> float:
    """How far a first touch found on F^(X) at ``x_onset`` moves when F^ less its position-periodic
    error is profiled there instead [m] (module notes, "The encoder's ripple"); 0 when the branch
    shows no periodic line or the stretch is too short to profile.

    Parameters
    ----------
    force, position : array_like
        F^ [N] and X [m] of one monotonic branch.
    x_onset : float
        The touch as :func:`path_breakpoints` located it [m].
    window : float
        The travel either side that the hinge profile reads [m] (the detector's ``interval``).
    """
    owner = "ripple_shift"
    f = as_signal(owner, "force", force, "N", min_samples=2)
    x = as_signal(owner, "position", position, "m", min_samples=2)
    require_same_length(owner, force=f, position=x)
    window = require_positive(owner, "window", window, "m")
    x_onset = require_finite(owner, "x_onset", x_onset, "m")
    return _ripple_shift(f, x, x_onset, window)


def _ripple_shift(f: np.ndarray, x: np.ndarray, x_b: float, window: float) -> float:
    fit_window = PERIODIC_WINDOW_PER_INTERVAL * window  # the sliding window of the periodic fit
    reach = RIPPLE_REACH_FIT_WINDOWS * fit_window
    g = without_periodic_error(f, x, window, span=(x_b - reach, x_b + reach))
    # the samples the profile reads: a window either side and a bin of slack for the grid's edge, well inside
    # the span (each has a whole fit window of it about it: reach - fit_window / 2 = 7.5 windows)
    near = np.abs(x - x_b) <= window + BIN_STEP
    if np.array_equal(g[near], f[near]):
        return 0.0
    found = _local_kink(g[near], x[near], x_b, window)
    return 0.0 if found is None else abs(found[0] - x_b)


def _pass_speed(t: np.ndarray, x: np.ndarray) -> float:
    """Travel-weighted median speed of a branch [m/s]: the speed at which half its travel is made
    faster (a release's turn and its standing lock, which travel little, do not weigh).  On lags of
    :data:`_SPEED_LAG` samples, so that the encoder's count does not read as speed."""
    return _median_speed(*_lag_speeds(t, x))


def _lag_speeds(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Speeds [m/s] and travels [m] over lags of :data:`_SPEED_LAG` samples (empty for a shorter branch)."""
    if x.size <= _SPEED_LAG:
        return np.zeros(0), np.zeros(0)
    dx = np.abs(x[_SPEED_LAG:] - x[:-_SPEED_LAG])
    dt = t[_SPEED_LAG:] - t[:-_SPEED_LAG]
    return dx / np.where(dt > 0.0, dt, np.inf), dx


def _median_speed(v: np.ndarray, dx: np.ndarray) -> float:
    """:func:`_pass_speed` from the lags' speeds and travels (:func:`_lag_speeds`) [m/s]."""
    if v.size == 0:
        return 0.0
    order = np.argsort(v, kind="stable")
    travel = np.cumsum(dx[order])
    if not travel[-1] > 0.0:
        return 0.0
    return float(v[order][np.searchsorted(travel, 0.5 * travel[-1])])


#: samples over which a branch's speed is read [-]: 10 ms at 1 kHz, 10 counts of the 1 um encoder at 1 mm/s
_SPEED_LAG = 10


def _release_window(t: np.ndarray, x: np.ndarray, interval: float) -> tuple[float, bool]:
    """Slope window of a releasing branch [m] and whether the branch is too fast to resolve its lift-off
    (module notes, "Fast releases"): ``interval``, or the travel of :data:`RELEASE_WINDOW_TIME` at the
    branch's speed when that is longer, at most :data:`RELEASE_MAX_WINDOW` (too fast beyond it)."""
    v, dx = _lag_speeds(t, x)
    # the median speed is one of the lags' speeds: when even the fastest travels no more than the
    # interval in RELEASE_WINDOW_TIME, the window is the interval whatever the median, and the sort
    # is not needed (a release at the thesis's 1.5 mm/s travels 0.15 mm)
    fast = bool(v.size) and RELEASE_WINDOW_TIME * float(np.max(v)) > interval
    window = max(interval, RELEASE_WINDOW_TIME * _median_speed(v, dx)) if fast else interval
    return min(window, RELEASE_MAX_WINDOW), window > RELEASE_MAX_WINDOW


def _fast_closing_touch(found: list[_Found], regs: list[TransitionRegion], f: np.ndarray, x: np.ndarray,
                        t: np.ndarray, window: float) -> tuple[list[_Found], list[TransitionRegion], float]:
    """A clamping branch's first touch, and the second finger's (the end of transition region I), located
    again over :data:`CLOSING_WINDOW_TIME` of the slider's travel at each, when that is longer than
    ``window`` (module notes, "Fast closings"); with the window the first touch is then located over [m]
    (``window`` when unchanged).

    Each window stops short of its neighbouring kinks (:data:`CLOSING_NEXT_SHARE` of the way to them);
    a location that leaves half its widened window, or a stretch too short to profile, keeps the touch
    as the detector found it."""
    first = next((j for j, o in enumerate(found) if o[0] == Pose.HALF_CONTACT), None)
    if first is None:
        return found, regs, window
    pz, xo, _, sys_sig = found[first]
    ends = [j for j, r in enumerate(regs) if r.pose == Pose.HALF_CONTACT and r.x_end > xo]
    locks = [o[1] for o in found if o[0] == Pose.FULL_CONTACT and o[1] > xo]
    x_lock = min(locks) if locks else math.inf
    x_second = regs[ends[0]].x_end if ends else math.inf
    got, wide = _relocated(f, x, t, xo, found[first][2], window, -math.inf, min(x_second, x_lock))
    out = list(found)
    if got is not None:
        out[first] = (pz, got[0], got[1], sys_sig)
        xo = got[0]
    regs_out = list(regs)
    if ends:
        r = regs[ends[0]]
        second, _ = _relocated(f, x, t, r.x_end, r.end_uncertainty, window, xo, x_lock)
        if second is not None:
            # the detector's 1-sigma stays a floor: the second touch's kink is weak, and the widened profile,
            # which averages the encoder's ripple out, states less than the location's error (0.6 rad/s, 94 mm,
            # taken whole and on its own sigma: 75 % within 2 sigma, python benchmarks/second_touch.py
            # --angular-frequency 0.6)
            regs_out[ends[0]] = r._replace(x_end=second[0], end_uncertainty=max(second[1], r.end_uncertainty))
    return out, regs_out, (wide if got is not None else window)


def _relocated(f: np.ndarray, x: np.ndarray, t: np.ndarray, x_b: float, sigma_b: float, window: float,
               before: float, after: float) -> tuple[tuple[float, float] | None, float]:
    """The kink at ``x_b`` (statistical 1-sigma ``sigma_b`` [m]) profiled again over the widened window of
    :func:`_fast_closing_touch`: its location [m] and statistical 1-sigma [m], or None where it stands as
    found, and that window [m]; ``before`` / ``after`` the neighbouring kinks [m] (+-inf: none).

    The widened profile's answer is taken in the share :func:`_closing_weight` of the window, the rest
    the detector's, so that the location moves continuously with the closing's speed: a robot closing
    at 2 mm/s sits at the widening's start, where an abrupt switch moved the worst of its touches by
    5 um and their largest stated sigma by half (benchmarks/session_robot_grasps.py, 20 rigs).

    The kink after bounds the window once the branch reaches a widened window past it: one nearer the
    branch's end is not yet a kink of the whole branch (a stream's partial branch showed one 0.26-0.38 mm
    from its end that the whole branch does not, and the monitor's refinement then differed from
    offline's by 11 um; benchmarks/monitor_vs_offline.py --angular-frequency 1, seed 8)."""
    wide = _closing_window(t, x, x_b, window)
    if float(np.max(x)) - after >= wide:
        wide = min(wide, CLOSING_NEXT_SHARE * (after - x_b))
    wide = min(wide, CLOSING_NEXT_SHARE * (x_b - before))
    if not wide > window:
        return None, window
    got = _local_kink(f, x, x_b, wide)
    if got is None or abs(got[0] - x_b) > 0.5 * wide:
        return None, window
    w = _closing_weight(wide, window)
    return (x_b + w * (got[0] - x_b), sigma_b + w * (got[1] - sigma_b)), wide


def _closing_weight(wide: float, window: float) -> float:
    """The share [-] of a widened profile's location in a fast closing's touch: rising linearly from 0 at
    ``wide = window`` to 1 at :data:`CLOSING_BLEND` times ``window`` (module notes, "Fast closings")."""
    return min(max((wide / window - 1.0) / (CLOSING_BLEND - 1.0), 0.0), 1.0)


def closing_window(t: ArrayLike, position: ArrayLike, x_onset: float, *, interval: float = 0.2e-3) -> float:
    """The travel either side of a clamping branch's first touch over which :func:`detect_contact_onsets`
    locates it [m] (module notes, "Fast closings"): ``interval``, or :data:`CLOSING_WINDOW_TIME` of the
    slider's travel at its mean speed over the ``interval`` of approach before the touch when that is
    longer, before the detector stops it short of the branch's next kink.  A stream that locates the
    touch on the branch seen so far (the monitor's refinement, :mod:`sensgrip.online.confirmation`)
    needs this much of the branch past the touch to locate it as the whole branch does.

    Parameters
    ----------
    t, position : array_like
        Time [s] and slider position X [m] of the clamping branch.
    x_onset : float
        The touch [m].
    interval : float
        The detector's ``interval`` [m] (thesis 0.2 mm).
    """
    owner = "closing_window"
    tt = as_signal(owner, "t", t, "s", min_samples=2)
    x = as_signal(owner, "position", position, "m", min_samples=2)
    require_same_length(owner, t=tt, position=x)
    return _closing_window(tt, x, require_finite(owner, "x_onset", x_onset, "m"),
                           require_positive(owner, "interval", interval, "m"))


def _closing_window(t: np.ndarray, x: np.ndarray, x_onset: float, window: float) -> float:
    """:func:`closing_window` on checked arrays: the slider's mean speed over the ``window`` of approach before
    the touch, that travel over its time (the speed the touch's change of speed starts from; not a per-sample
    speed, which the encoder's count would make depend on the sampling rate)."""
    near = np.flatnonzero((x >= x_onset - window) & (x <= x_onset))
    if near.size < 2:
        return window
    span = float(t[near[-1]] - t[near[0]])
    speed = float(np.ptp(x[near])) / span if span > 0.0 else 0.0
    return max(window, CLOSING_WINDOW_TIME * speed)


def _sought_lift_off(f: np.ndarray, x: np.ndarray, window: float, x_clamp: float) -> tuple[_Found | None, float]:
    """The first finger's lift-off on a releasing branch whose own scan did not show it, sought between
    :data:`RELEASE_SEARCH_BELOW` below and :data:`RELEASE_SEARCH_ABOVE` above the clamping onset
    ``x_clamp`` [m] (module notes, "Fast releases").

    The candidate is the largest local maximum of the slope-increase scan in that range (a maximum of
    the scan over half a window either side: the flank of a kink outside, the second finger's
    lift-off, is none) standing :data:`RELEASE_GUIDED_Z` robust sigmas of the branch's scan above
    zero; it is located and given its uncertainty by the profile as any breakpoint, and kept when
    the location stays in the range, the slope increases and a whole window of open side remains.
    Returns the onset (or None) and the best candidate's significance [robust sigmas]."""
    b = _bin_path(f, x, BIN_STEP)
    if b.u.size < 4 * MIN_SEGMENT_BINS:
        return None, 0.0
    half_bins = _half_bins(window)
    delta, _, _ = _kink_scan(b, half_bins)
    nz = delta[delta != 0.0]
    if nz.size < 3:
        return None, 0.0
    noise = robust_sigma(nz)
    if not noise > 0.0:
        return None, 0.0
    xb = b.x0 + b.u * b.scale
    lo_x, hi_x = x_clamp - RELEASE_SEARCH_BELOW, x_clamp + RELEASE_SEARCH_ABOVE
    reach = max(half_bins // 2, 1)
    best, z_best = None, 0.0
    for j in np.flatnonzero((xb >= lo_x) & (xb <= hi_x) & (delta > 0.0)):
        if delta[j] < float(np.max(delta[max(j - reach, 0):j + reach + 1])):
            continue
        if delta[j] / noise > z_best:
            best, z_best = int(j), float(delta[j] / noise)
    if best is None or z_best < RELEASE_GUIDED_Z:
        return None, z_best
    lo, hi = max(best - half_bins, 0), min(best + half_bins, b.u.size)
    if hi - lo < 2 * MIN_SEGMENT_BINS + 1:
        return None, z_best
    u, su, _, k0, k1, _ = _refine(b, lo, hi)
    x_on = b.x0 + u * b.scale
    if not (lo_x <= x_on <= hi_x and k1 > k0 and (u - b.u[0]) * b.scale >= window):
        return None, z_best
    return (Pose.HALF_CONTACT, float(x_on), float(su * b.scale), ONSET_SYSTEMATIC_SIGMA), z_best


class _Grasp(NamedTuple):
    """What a releasing branch knows of the grasp it leaves: the clamping half-contact onset [m], where
    the clamping branch before it turned [m] (above that onset: in contact) and the clamping
    full-contact onset [m] (None: no lock detected)."""

    x_clamp: float
    turn_x: float
    lock_clamp: float | None


def _grasp_left(x: np.ndarray, runs: list[tuple[int, int, int]], n_run: int,
                clamping: dict[Pose, list[tuple[float, float, float]]], interval: float) -> _Grasp | None:
    """The grasp the releasing run ``runs[n_run]`` leaves: the run before it is a clamping one that
    turned more than ``interval`` [m] past the clamping half-contact onset of the path's searched
    clamping branches (:func:`_search_runs` reads those first; in contact, so a lift-off must follow);
    None otherwise."""
    half = clamping.get(Pose.HALF_CONTACT)
    if not half or n_run == 0 or runs[n_run - 1][2] < 0:
        return None
    a, b, _ = runs[n_run - 1]
    x_clamp, turn_x = _combine(half)[0], float(np.max(x[a:b]))
    if turn_x <= x_clamp + interval:
        return None
    lock = clamping.get(Pose.FULL_CONTACT)
    return _Grasp(x_clamp, turn_x, None if not lock else _combine(lock)[0])


def _checked_release(found: list[_Found], regs: list[TransitionRegion], f: np.ndarray, x: np.ndarray,
                     t: np.ndarray, window: float, too_fast: bool, grasp: _Grasp | None,
                     notes: list[str]) -> tuple[list[_Found], list[TransitionRegion]]:
    """A releasing branch's onsets, checked (module notes, "Fast releases").

    A half-contact onset on a branch ``too_fast`` to resolve one is dropped, with a note.  With the
    ``grasp`` the branch leaves (a clamping branch that turned in contact), the branch must show the
    lift-off: a half-contact onset more than :data:`MAX_RELEASE_SHIFT` above the clamping onset is not
    the first finger's (the lock's or the second finger's), one as far below it is a kink of the free
    path, and either is dropped, a missing one is sought near the clamping onset
    (:func:`_sought_lift_off`), and what stays unseen is said in ``notes``.  The branch's samples are
    classified from the onsets that are kept."""
    half = next((o for o in found if o[0] == Pose.HALF_CONTACT), None)
    full = next((o for o in found if o[0] == Pose.FULL_CONTACT), None)
    if grasp is None and not too_fast:
        return found, regs

    def how() -> str:
        # the pass described, for a note only: formed when one is written (the speed's sort cost
        # ~0.3 ms per releasing branch of the throughput log, where no note is written)
        text = f"the releasing pass at {t[0]:.3f}-{t[-1]:.3f} s ran at {_pass_speed(t, x) / MM:.3g} mm/s"
        if grasp is not None:
            reach = 0.1 * MM  # the note counts the samples of a 0.2 mm span (the thesis's interval) about the onset
            near = int(np.count_nonzero(np.abs(x - grasp.x_clamp) <= reach))
            text += f" ({near} samples within {reach / MM:.2g} mm of the clamping onset, {grasp.x_clamp / MM:.3f} mm)"
        return text

    seen = half is not None  # the branch's own scan showed a half-contact kink
    # a kink far below the clamping onset is no lift-off either: one of the free path's own (the free gripper
    # stiffens as it opens; a fast release's wide windows read one at X = -0.07 mm for a lift-off at 5.85 mm)
    if seen and (too_fast or (grasp is not None and abs(half[1] - grasp.x_clamp) > MAX_RELEASE_SHIFT)):
        found = [o for o in found if o is not half]
        regs = [r for r in regs if r.pose != Pose.HALF_CONTACT]
        half = None
    unseen = ", and that pass's contact samples are read as no contact"
    if too_fast and (grasp is not None or seen):  # (an untouched gripper that opens fast has nothing to say)
        notes.append(f"no releasing half-contact onset: {how()}; F^'s slopes need {RELEASE_WINDOW_TIME:g} s of travel "
                     f"either side of a lift-off, more than the {RELEASE_MAX_WINDOW / MM:g} mm the first finger's "
                     f"half contact spans: the release is too fast to resolve{unseen}")
    elif half is None and grasp is not None:
        sought, z = _sought_lift_off(f, x, window, grasp.x_clamp)
        if sought is not None:
            found = [sought, *found]
        else:
            notes.append(f"no releasing half-contact onset: {how()}, and no slope increase of F^(X) over "
                         f"{window / MM:.2g} mm windows stood {RELEASE_GUIDED_Z:g} robust sigmas above the pass's "
                         f"scatter within {-RELEASE_SEARCH_BELOW / MM:+.1f}..{RELEASE_SEARCH_ABOVE / MM:+.1f} mm of the "
                         f"clamping onset (best {z:.1f}): the lift-off is not resolved{unseen}")
    if grasp is not None and full is None and grasp.lock_clamp is not None and grasp.turn_x > grasp.lock_clamp:
        notes.append(f"no releasing full-contact onset: the grasp locked (clamping full-contact onset "
                     f"{grasp.lock_clamp / MM:.3f} mm), but {how()} and its F^(X) shows no lock: the lock's lift-off is "
                     "not resolved, and that pass's locked samples are read as half contact or no contact")
    return found, regs


def _onset_sample(sel: np.ndarray, xs: np.ndarray, xo: float, code: int) -> int:
    """The sample at which the path passes the onset: first reaching X >= xo (clamping), or first
    falling below xo after having been at or above it (releasing, the contact is left)."""
    at = xs >= xo
    if code > 0:
        hits = np.flatnonzero(at)
    else:
        hits = np.flatnonzero(~at[1:] & at[:-1]) + 1
    if hits.size:
        return int(sel[hits[0]])
    return int(sel[np.argmin(np.abs(xs - xo))])


#: samples per block of the log-length scans of the path codes [-]: temporaries of a few MB at most
#: (fresh log-length temporaries cost more than the scans themselves on a 1e7-sample log)
_SCAN_BLOCK = 1 << 18


def path_runs(codes: np.ndarray) -> list[tuple[int, int, int]]:
    """Contiguous runs ``(start, stop, code)`` of equal path codes (the monotonic branches), in order."""
    cuts = []
    for a in range(0, codes.size - 1, _SCAN_BLOCK):  # where the code changes: np.diff's nonzeros, per block
        e = min(a + _SCAN_BLOCK, codes.size - 1)
        cuts.append(np.flatnonzero(codes[a + 1:e + 1] != codes[a:e]) + (a + 1))
    cut = np.concatenate(cuts) if cuts else np.zeros(0, dtype=np.intp)
    starts = np.r_[0, cut]
    stops = np.r_[cut, codes.size]
    return [(int(a), int(b), int(codes[a])) for a, b in zip(starts, stops, strict=True)]



def _is_path_code(codes: np.ndarray) -> bool:
    """Whether every code is +1 or -1 (block by block)."""
    return all(bool(np.all((blk == 1) | (blk == -1)))
               for blk in (codes[a:a + _SCAN_BLOCK] for a in range(0, codes.size, _SCAN_BLOCK)))


def _collect(found: list[_Found], regs: list[TransitionRegion], a: int, b: int,
             xs: np.ndarray, code: int, per_path: dict[int, dict[Pose, list[tuple[float, float, float]]]],
             crossing: dict[tuple[int, Pose], int],
             ends: dict[tuple[int, Pose], list[tuple[float, float, float]]]) -> None:
    for pz, xo, sig, sys_sig in found:
        per_path[code].setdefault(pz, []).append((xo, sig, sys_sig))
        crossing.setdefault((code, pz), _onset_sample(np.arange(a, b), xs, xo, code))
    for rg in regs:
        # a region's end is a plain breakpoint (the second finger's touch): the branch's statistical
        # 1-sigma, and the detector's systematic offset as an onset's
        ends.setdefault((code, rg.pose), []).append((rg.x_end, rg.end_uncertainty, ONSET_SYSTEMATIC_SIGMA))


def _combine(values: list[tuple[float, float, float]]) -> tuple[float, float]:
    """Mean and 1-sigma of one onset over a path's passes, from (x, statistical, systematic 1-sigma).

    The mean weighs the passes by their statistical variance.  Its statistical 1-sigma falls
    with the passes and is not below the spread's standard error; the systematic one does not
    fall (an error that repeats pass to pass - the detector's offset, the hinges' creep while the
    grasp is locked - is shared by every pass), so it enters as the same weighted mean of the
    passes' systematic 1-sigmas, in quadrature.
    """
    # one conversion of the list (the releasing branches of a long log ask for the mean of all the
    # clamping passes so far, each: three comprehensions per call had cost ~0.3 s at 1e7 samples)
    table = np.array(values, dtype=float).reshape(-1, 3)
    x, sys_sig = table[:, 0], table[:, 2]
    s = np.maximum(table[:, 1], 1e-12)
    w = 1.0 / s**2
    # about the first pass's value: passes that agree (a tiled log) give it back exactly, whatever the weights
    mean = float(x[0] + np.sum(w * (x - x[0])) / np.sum(w))
    sigma = math.sqrt(1.0 / float(np.sum(w)))
    if x.size > 1:
        sigma = max(sigma, float(np.std(x, ddof=1)) / math.sqrt(x.size))
    return mean, math.hypot(sigma, float(np.sum(w * sys_sig) / np.sum(w)))


class _Search(NamedTuple):
    """What :func:`_search_runs` found on a log's branches."""

    per_path: dict[int, dict[Pose, list[tuple[float, float, float]]]]
    crossing: dict[tuple[int, Pose], int]
    ends: dict[tuple[int, Pose], list[tuple[float, float, float]]]
    notes: list[str]
    too_fast: set[int]  # releasing branches (run numbers) too fast to resolve a lift-off


def _search_runs(tt: np.ndarray, f: np.ndarray, x: np.ndarray, runs: list[tuple[int, int, int]], searched: set[int],
                 partial: list[int], method: str, interval: float, levels: tuple[float, float],
                 seek_second_touch: bool = True, reading: ReadingCorrection | None = None) -> _Search:
    """Onsets of the ``searched`` branches (run numbers), then the full contact of the ``partial`` ones;
    with ``reading``, each branch's first touch moved to where it lies on the reading less its error."""
    per_path: dict[int, dict[Pose, list[tuple[float, float, float]]]] = {1: {}, -1: {}}
    ends: dict[tuple[int, Pose], list[tuple[float, float, float]]] = {}
    crossing: dict[tuple[int, Pose], int] = {}  # sample of the first searched branch's crossing
    k_free: dict[int, list[float]] = {1: [], -1: []}
    notes: list[str] = []
    too_fast_runs: set[int] = set()
    # the first touch's ripple shift (module notes, "The encoder's ripple"), read on each path's first pass
    # that shows one: the encoder's error repeats with X, so every pass of the path shares it
    ripple: dict[int, float] = {}
    # the first touch's move onto the corrected reading and its sigma, read likewise (module notes,
    # "The reading's own error"); None where the correction did not apply
    moved: dict[int, tuple[float, float] | None] = {}
    # the clamping branches first: a releasing branch is checked against the grasp it leaves, whose clamping
    # onset a later pass from the open gripper may be the first to show (an Experiment-2 log starts part-way,
    # at the bias current, and its first release comes before its first clamping pass from the open end)
    order = sorted(searched, key=lambda n: (runs[n][2] < 0, n))
    for n_run in order:
        a, b, code = runs[n_run]
        xs, fs = x[a:b], f[a:b]
        p = Path.CLAMPING if code > 0 else Path.RELEASING
        if method == "threshold":
            found, regs = _threshold_path(fs, xs, BranchDirection(code), interval, levels=levels)
        else:
            cut = (code > 0 and b == x.size) or (code < 0 and a == 0)
            # a fast release's slopes over the time F^'s error needs to average (module notes, "Fast releases")
            window, too_fast = (interval, False) if code > 0 else _release_window(tt[a:b], xs, interval)
            if too_fast:
                too_fast_runs.add(n_run)
            found, regs, kf = _breakpoint_path(fs, xs, p, window, cut, seek_second_touch=seek_second_touch)
            # the window the first touch was located over: wider on a fast closing (module notes, "Fast closings")
            locate = window
            if code > 0:
                found, regs, locate = _fast_closing_touch(found, regs, fs, xs, tt[a:b], window)
                if found and all(o[0] == Pose.FULL_CONTACT for o in found):
                    notes.append(f"the clamping pass at {tt[a]:.3f}-{tt[b - 1]:.3f} s shows a lock (X = {found[0][1]:.6g} m) "
                                 "and no first touch before it: the touch did not stand out of the scan (a closing too "
                                 "fast for it, or a pass that started in contact), so no half-contact onset is read "
                                 "from this pass")
            if math.isfinite(kf) and kf > 0.0:
                k_free[code].append(kf)
            if code < 0:
                found, regs = _checked_release(found, regs, fs, xs, tt[a:b], window, too_fast,
                                               _grasp_left(x, runs, n_run, per_path[1], interval), notes)
            # (not on a fast release's widened window: the encoder's lines average out over it, and the shift
            # read there had doubled the stated sigma of lift-offs the ringing's profile already held)
            if window <= interval:
                if reading is not None:
                    found = _on_corrected_reading(found, fs, xs, locate, reading, a, b, moved, code)
                # the shift is read on the reading as measured: how far the ripple can move the kink stays
                # in the sigma of a touch located on the corrected reading (module notes)
                found = [_with_ripple(o, fs, xs, locate, code, ripple) for o in found]
        _collect(found, regs, a, b, xs, code, per_path, crossing, ends)
    # branches that start part-way: past the path's half-contact onset they can still show the
    # full contact (e.g. the first clamping pass of a log that starts at the bias current)
    for n_run in partial:
        a, b, code = runs[n_run]
        half = per_path[code].get(Pose.HALF_CONTACT)
        xs, fs = x[a:b], f[a:b]
        if not half or float(np.min(xs)) <= _combine(half)[0] or Pose.FULL_CONTACT in per_path[code]:
            continue
        p = Path.CLAMPING if code > 0 else Path.RELEASING
        if method == "threshold":
            found, regs = _threshold_path(fs, xs, BranchDirection(code), interval, full_only=True, levels=levels)
        elif k_free[code]:
            cut = (code > 0 and b == x.size) or (code < 0 and a == 0)
            found, regs, _ = _breakpoint_path(fs, xs, p, interval, cut, k_free_known=float(np.median(k_free[code])))
        else:
            continue
        _collect(found, regs, a, b, xs, code, per_path, crossing, ends)
    return _Search(per_path, crossing, ends, notes, too_fast_runs)


#: a first touch's reading correction (module notes, "The reading's own error"): called with a branch's
#: first and end sample, the touch as located on the reading [m] and the detector's window [m]; returns
#: the branch's corrected stretch about the touch, or None (analyze builds it from the calibration,
#: :func:`sensgrip.estimation.reading_error.corrected_stretch`)
ReadingCorrection = Callable[[int, int, float, float], "CorrectedStretch | None"]


def _on_corrected_reading(found: list[_Found], f: np.ndarray, x: np.ndarray, window: float,
                          reading: ReadingCorrection, a: int, b: int,
                          moved: dict[int, tuple[float, float] | None], code: int) -> list[_Found]:
    """The branch's first touch moved to where it lies on the corrected reading (module notes, "The
    reading's own error"): located again there on the path's first branch that shows a touch, the move
    and its sigma held for the path's other branches (the scale's error repeats with X); unchanged when
    the correction does not apply (no lines, too short a free path) or the kink leaves the window."""
    first = next((j for j, o in enumerate(found) if o[0] == Pose.HALF_CONTACT), None)
    if first is None:
        return found
    pz, xo, sig, sys_sig = found[first]
    if code not in moved:
        moved[code] = None
        stretch = reading(a, b, xo, window)
        if stretch is not None:
            s = slice(stretch.start, stretch.start + stretch.position.size)
            k = int(np.argmin(np.abs(x[s] - xo)))
            guess = float(stretch.position[k] + (xo - x[s][k]))
            near = np.abs(stretch.position - guess) <= window + BIN_STEP
            got = _local_kink(stretch.force[near], stretch.position[near], guess, window)
            if got is not None and abs(got[0] - guess) <= 0.5 * window:
                moved[code] = (got[0] - xo, stretch.error_sigma)
                out = list(found)
                out[first] = (pz, got[0], got[1], math.hypot(sys_sig, stretch.error_sigma))
                return out
        return found
    held = moved[code]
    if held is None:
        return found
    shift, sigma = held
    out = list(found)
    out[first] = (pz, xo + shift, sig, math.hypot(sys_sig, sigma))
    return out


def _with_ripple(onset: _Found, f: np.ndarray, x: np.ndarray, window: float, code: int,
                 ripple: dict[int, float]) -> _Found:
    """A half-contact onset with its path's ripple shift (read on the path's first pass that shows one,
    then kept in ``ripple``) added to its systematic 1-sigma in quadrature; any other onset unchanged."""
    pz, xo, sig, sys_sig = onset
    if pz != Pose.HALF_CONTACT:
        return onset
    if code not in ripple:
        ripple[code] = _ripple_shift(f, x, xo, window)
    return pz, xo, sig, math.hypot(sys_sig, ripple[code])


def _promoted_runs(x: np.ndarray, runs: list[tuple[int, int, int]], travel: list[tuple[int, int, int, int]],
                   searched: set[int], found: _Search, interval: float) -> set[int]:
    """Part-way branches of a path with no branch from the open end that the other path shows to
    start free of contact (module notes, "Part-way branches"): searched as the others.

    * a clamping branch, when the releasing path's half-contact onset (its lift-off) lies more than
      ``interval`` + :data:`RELEASE_SEARCH_ABOVE` above the branch's lowest X (the clamping touch lies at
      most that much below the lift-off), or the releasing path, searched and never too fast, shows no
      contact at all (a release that ended below the grasp's start);
    * a releasing branch, when it reaches more than ``interval`` + :data:`RELEASE_SEARCH_BELOW` below the
      clamping half-contact onset (a log that ends during the release, past the lift-off: the window
      below it is free travel).
    """
    promoted: set[int] = set()
    for code in (1, -1):
        if any(runs[n][2] == code for n in searched):
            continue
        other_searched = [n for n in searched if runs[n][2] == -code]
        if not other_searched:
            continue
        half = found.per_path[-code].get(Pose.HALF_CONTACT)
        other_contact = bool(found.per_path[-code])
        for n, a, b, c in travel:
            if c != code or n in searched:
                continue
            low = float(np.min(x[a:b]))
            # margins: the clamping touch lies at most RELEASE_SEARCH_ABOVE below the lift-off and at
            # most RELEASE_SEARCH_BELOW above it (the hinges' creep between them), and a whole window of
            # free travel must lie below the onset
            if code > 0:
                ok = (half is not None and _combine(half)[0] > low + interval + RELEASE_SEARCH_ABOVE) or (
                    not other_contact and not (found.too_fast & set(other_searched)))
            else:
                ok = half is not None and low < _combine(half)[0] - interval - RELEASE_SEARCH_BELOW
            if ok:
                promoted.add(n)
    return promoted


def _part_way_notes(tt: np.ndarray, x: np.ndarray, runs: list[tuple[int, int, int]],
                    travel: list[tuple[int, int, int, int]], searched: set[int],
                    per_path: dict[int, dict[Pose, list[tuple[float, float, float]]]], x_open: float,
                    interval: float) -> list[str]:
    """What a path none of whose branches was searched leaves unseen, in words, when the other path
    touched (module notes, "Part-way branches")."""
    notes = []
    for code, name, other in ((1, "clamping", "releasing"), (-1, "releasing", "clamping")):
        if any(runs[n][2] == code for n in searched) or not per_path[-code]:
            continue
        part = [(a, b) for n, a, b, c in travel if c == code]
        if not part:
            continue
        a, b = part[0]
        low = float(np.min(x[a:b]))
        why = ("the log ends before it reaches the open end" if b == x.size and code < 0
               else "its lowest X lies above the log's open end")
        notes.append(f"no {name} onset searched: the {name} pass at {tt[a]:.3f}-{tt[b - 1]:.3f} s starts part-way "
                     f"({why}: {low / MM:.3f} mm against {x_open / MM:.3f} mm), and the {other} path does not show "
                     f"it {'starting free of contact' if code > 0 else 'reaching a window past the lift-off'}: "
                     f"its contacts are read only from the {other} path")
    return notes


def detect_contact_onsets(t: ArrayLike, force: ArrayLike, position: ArrayLike, *, method: str = "breakpoint",
                          interval: float = 0.2e-3, path: ArrayLike | None = None,
                          levels: tuple[float, float] = (CONTACT_THRESHOLD, FULL_CONTACT_THRESHOLD),
                          seek_second_touch: bool = True, reading: ReadingCorrection | None = None) -> PoseResult:
    """Pose per sample, contact onsets and transition regions of a log (module notes).

    Each monotonic branch (a contiguous run of one path) that starts from the open end of the
    log (its smallest X within ``interval`` of the log's) is searched on its own; branches that
    start part-way cannot show the first contact and are only classified, unless their path has no
    branch from the open end and the other path shows them free (module notes, "Part-way branches").
    (A log of one period of Experiment 2 starts and ends at the bias current 0.5 A: its clamping
    passes are both partial, and a clamping contact beyond X(0.5 A) is then not detected; record
    1.5 periods.
    Joining the two partial passes was tried and rejected: the hinge creep drifts over the
    first seconds of a log, and the joined pass showed false kinks at the join.)  The onsets of a
    path are the inverse-variance means over its searched branches, with the statistical 1-sigma
    averaged down and the systematic one not (module notes, Uncertainty), and every sample of
    the path is classified by them.

    Parameters
    ----------
    t : array
        Time per sample [s].
    force : array
        Actuator force estimate F^ per sample [N].
    position : array
        Slider position X per sample [m].
    method : str
        ``"breakpoint"`` (default, no stiffness level) or ``"threshold"`` (thesis, 400 N/m).
    interval : float
        Eq 21 interval of the threshold method, and the slope window on each side of a
        breakpoint [m] (thesis 0.2 mm).
    path : array, optional
        Path per sample (+1 clamping, -1 releasing), e.g. from :func:`label_paths` on a clean
        commanded current; default :func:`label_paths` on the position.
    levels : (float, float)
        Half- and full-contact stiffness levels of the threshold method [N/m]; default the
        thesis's :data:`CONTACT_THRESHOLD` and :data:`FULL_CONTACT_THRESHOLD` (nylon gripper).
        A design of another stiffness needs its own (``sensgrip.estimation.levels``); unused by the
        breakpoint method.
    seek_second_touch : bool
        Seek a second finger's touch that a branch did not show on F^ less its periodic error
        (:func:`_second_touch`; default).  False skips that search, ~4 ms a branch: for a caller that
        reads the onsets only (the streaming monitor's confirmations inside its 1 kHz update).
    reading : callable, optional
        The first touch's reading correction (:data:`ReadingCorrection`; module notes, "The reading's
        own error"; the breakpoint method only, and not on a fast release's widened window).  None:
        the touches as located on the reading.

    Returns
    -------
    PoseResult
        No onset (and every sample NO_CONTACT) when no contact is detected.
    """
    owner = "detect_contact_onsets"
    tt = as_signal(owner, "t", t, "s", min_samples=2)
    f = as_signal(owner, "force", force, "N", min_samples=2)
    x = as_signal(owner, "position", position, "m", min_samples=2)
    require_same_length(owner, t=tt, force=f, position=x)
    method = require_choice(owner, "method", method, METHODS)
    interval = require_positive(owner, "interval", interval, "m")
    if not (isinstance(levels, tuple) and len(levels) == 2):
        raise InputError(f"{owner}: levels must be a (half, full) pair of stiffness levels [N/m], got {levels!r}")
    levels = (require_positive(owner, "levels[0]", levels[0], "N/m"), require_positive(owner, "levels[1]", levels[1], "N/m"))
    if not levels[1] > levels[0]:
        raise InputError(f"{owner}: levels must rise from half to full contact, got {levels!r} N/m")
    codes = label_paths(x) if path is None else np.asarray(path)
    if codes.shape != x.shape or not _is_path_code(codes):
        raise InputError(f"{owner}: path must hold +1 (clamping) or -1 (releasing) per sample, shape {x.shape}")
    codes = codes.astype(CODE_DTYPE, copy=False)  # PoseResult copies it (it may be the caller's)
    runs = path_runs(codes)
    x_open = float(np.min(x))
    # the branches that start from the open end of the log are searched; the others start part-way
    travel = [(n, a, b, code) for n, (a, b, code) in enumerate(runs)
              if b - a >= 2 and float(np.ptp(x[a:b])) >= 2.0 * interval]
    searched = {n for n, a, b, _ in travel if float(np.min(x[a:b])) <= x_open + interval}
    if reading is not None and not callable(reading):
        raise InputError(f"{owner}: reading must be a callable (a ReadingCorrection) or None, got "
                         f"{type(reading).__name__}")
    found = _search_runs(tt, f, x, runs, searched, [n for n, *_ in travel if n not in searched], method,
                         interval, levels, seek_second_touch, reading)
    # a path none of whose branches reaches the log's open end (module notes, "Part-way branches")
    promoted = _promoted_runs(x, runs, travel, searched, found, interval)
    if promoted:
        searched |= promoted
        found = _search_runs(tt, f, x, runs, searched, [n for n, *_ in travel if n not in searched], method,
                             interval, levels, seek_second_touch, reading)
    per_path, crossing, ends, notes = found.per_path, found.crossing, found.ends, found.notes
    notes.extend(_part_way_notes(tt, x, runs, travel, searched, per_path, x_open, interval))
    onsets: list[ContactOnset] = []
    regions: list[TransitionRegion] = []
    levels: dict[int, list[tuple[int, float]]] = {1: [], -1: []}  # (pose code, onset X) per path
    for code, p in ((1, Path.CLAMPING), (-1, Path.RELEASING)):
        for pz in (Pose.HALF_CONTACT, Pose.FULL_CONTACT):
            values = per_path[code].get(pz)
            if not values:
                continue
            xo, sig = _combine(values)
            levels[code].append((int(pz), xo))
            k = crossing[(code, pz)]
            xv = [v for v, _, _ in values]
            onsets.append(ContactOnset(pose=pz, path=p, x=xo, t=float(tt[k]), uncertainty=sig, index=k,
                                       method=method, passes=len(values), spread=float(max(xv) - min(xv))))
            if (code, pz) in ends:
                # the end: the passes' plain mean; its sigma combined as an onset's (_combine)
                x_end = float(np.mean([v for v, _, _ in ends[(code, pz)]]))
                regions.append(TransitionRegion(pz, p, xo, max(xo, x_end), _combine(ends[(code, pz)])[1]))
    # classify on the branch's travel so far (running maximum of X on clamping, minimum on
    # releasing): the pose then changes once per branch and read noise at an onset cannot chatter;
    # branch by branch, half contact first, so full contact overrides it
    pose = np.zeros(x.size, dtype=CODE_DTYPE)
    for a, b, code in runs:
        if not levels[code]:
            continue
        travel = np.maximum.accumulate(x[a:b]) if code > 0 else np.minimum.accumulate(x[a:b])
        for pz_code, xo in levels[code]:
            pose[a:b][travel >= xo] = pz_code
    pose.setflags(write=False)  # made here and frozen: PoseResult keeps it without a copy
    return PoseResult(onsets=tuple(onsets), pose=pose, path=codes, transition_regions=tuple(regions),
                      method=method, notes=tuple(notes))
