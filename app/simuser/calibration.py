"""Where the simulated user's numbers come from.

Target (Klee et al. 2015, Table 1, 40 trials, two people):

    column                 A            B             C      D
    execution time [s]     11.6 +- 1.8  32.0 +- 12.3  53.0   78.0
    interactions           0            2.1           3.3    3.5

Column A is the robot alone (instantiate, plan, move at speed ratio 0.3). So
one repositioning interaction costs about (32.0 - 11.6) / 2.1 = 9.7 s in
column B. The robot's side of it (checking the expectation, re-instantiating,
selecting a pose, planning the next request, a failed plan on 2015 hardware)
is taken as ~2.5 s, which leaves ~7.2 s for the person's side: from the prompt
appearing to the vision module seeing the person stopped again (its gamma,
0.6 s, included). That is ``PERSON_SIDE_TARGET_S``; the shipped profiles
meet it on average for a typical 0.4 m request (measured through the vision
pipeline by ``tests/simuser/test_calibration.py``: tall ~6 s, short ~8 s,
in a wheelchair ~0.4 s more). Where planning takes no simulated time (the
batch experiments), the robot's share is smaller than 2.5 s and both columns A
and B land below the paper's by about the paper's planning and computing
time. The person's parts:

- **reaction** (prompt shown -> first motion), mean 4.0 s by default: noticing
  the screen changed (~0.5-1 s, the person is watching the robot's arm),
  reading a prompt of 6-9 words on Baxter's small screen from ~1.4 m at
  ~150-200 words per minute, the usual rate of older readers of short text
  (~2-3 s), deciding, and gait initiation: the anticipatory postural
  adjustment before the first step takes ~0.4-0.6 s (e.g. Halliday et al.
  1998, Gait & Posture 8:8-14). The paper's two people "took different times
  to respond" (C and D were bimodal; section 4.2: 34.2 +- 29.4 s for the
  shorter person against 36.5 +- 8.5 s for the taller), so the shipped
  "short" profiles react later and far more variably (5.5 +- 2.5 s) than the
  "tall" ones (4.0 +- 1.2 s).
- **moving**: a request moves 0.1-0.6 m, one or two careful steps, never
  steady gait. Comfortable steady gait of adults 60-79 is ~1.3 m/s (Bohannon
  1997, Age and Ageing 26:15-19), but a short careful step with its weight
  shift takes ~1 s, and a person asked to move "0.4 m" checks where they are
  going: the mean speed of a repositioning move is taken as 0.25 m/s (tall;
  0.22 short) along a min-jerk profile (peak 1.875 x mean), and no voluntary
  move is shorter than 1.8 s (one careful step and settling onto both
  feet; 1.9 s for the shorter person). Wheelchair users' steady speed is ~0.8-1 m/s in
  the community, but short manoeuvres in place (grasping the rims, a half
  push, braking) are slower: the wheelchair profiles use 0.18 / 0.16 m/s.
- **turning** in place: 40 deg/s mean when standing (a careful 90 degree turn
  in ~2 s; older adults' 180 degree turns take 2-3 s), 25-28 deg/s in a
  wheelchair.
- **arm**: raising an arm part by 0.1-0.3 m, mean 0.3 m/s (a slow deliberate
  reach).

Case C and D times then follow from the extra (failed) requests the robot
makes before it has learned the limits; nothing here is tuned to them.

Sensor and body noise (the vision module's stop threshold epsilon must stay
above these):

- **tracker noise**: the paper's sensor is a Kinect v1 with OpenNI/NITE. The
  Kinect v2 recordings in ``shared/data/kinect2`` (a person standing while
  gesturing, 2.7 m away) show still trunk joints wandering with sd 2-10 mm and
  under 1 mm frame to frame (smoothed, temporally correlated); over a
  0.6 s window (the stop detector's gamma) the calmest one (Ges02) moves a
  trunk joint by 5 mm (median) and 10-17 mm (99th percentile) from the
  window's last sample. The Kinect v1 tracker is noisier than v2 (Wang et al.
  2015, "Evaluation of pose tracking accuracy in the first and second
  generations of Microsoft Kinect", ICHI) and hands and feet are the worst
  tracked joints. Chosen: sd per axis 6 mm for head, neck, torso, shoulders
  and hips; 8 mm for elbows and knees; 15 mm for hands and feet, so that the
  same 0.6 s window statistic is about twice the v2 one (11 mm median, 23 mm
  99th percentile for head and torso, 6 degrees at most for the orientations),
  and a still person shows no spurious "moving" in 30 simulated minutes with
  the vision defaults (gamma 0.6 s, epsilon 4 cm and 10 degrees; checked by
  ``tests/simuser/test_user.py``). First-order
  autoregressive in time. Three quarters of the trunk's variance is common to
  the whole skeleton (1.5 s time constant: the tracker fits the whole body at
  once, so neighbouring joints err together; independent errors on neck and
  head, 18 cm apart, would tilt the head by degrees per frame); the rest is
  independent per joint and axis (0.4 s time constant, the tracker's
  smoothing).
- **tremor**: quiet-standing postural sway is a few mm (centre of pressure sd
  ~3-6 mm in healthy older adults); physiological hand tremor is below 1 mm.
  Chosen: 3 mm sd whole-body sway (1 s time constant) and the same sd on the
  hands (0.1 s time constant).
- **fidgets**: 2 per minute while the robot moves, 0.12 m each (an arm raised
  and lowered again, or a shift of the body and back): larger than a stop
  epsilon of 5-10 cm, so each one exercises turn-taking. Chosen, not measured.
- **dropouts**: the paper reports tracking "problems when the robot arms
  occluded the field of view"; chosen: an occlusion of the head or torso by
  the robot's arm loses the person with probability 0.3, for 1.0 +- 0.5 s.
"""

from __future__ import annotations

START_X = 1.4  # [m] a default start too far for Baxter to reach the head (cases B-D)

PAPER_B_PER_INTERACTION_S = (32.0 - 11.6) / 2.1  # [s] Table 1: (B - A) / interactions in B
ROBOT_SIDE_PER_INTERACTION_S = 2.5  # [s] assumed robot share of one interaction (see above)
PERSON_SIDE_TARGET_S = PAPER_B_PER_INTERACTION_S - ROBOT_SIDE_PER_INTERACTION_S  # ~7.2 s

REACTION_MEAN_S = 4.0  # [s] screen -> first motion (notice + read + gait initiation)
REACTION_SD_S = 1.5  # [s]
REACTION_MIN_S = 0.4  # [s] nobody reacts faster than a simple reaction time plus a glance

WALKING_MPS = 0.25  # [m/s] mean speed of a short repositioning move
TURNING_DPS = 40.0  # [deg/s] mean turning speed in place
ARM_MPS = 0.3  # [m/s] mean speed of an arm part
MIN_MOVE_S = 1.8  # [s] the shortest voluntary move (one careful step, settling)
ACCURACY_SD = 0.05  # relative sd of the distance moved versus the requested one


TREMOR_M = 0.003  # [m] sd of postural sway and hand tremor
SWAY_TAU_S = 1.0  # [s] time constant of postural sway
HAND_TREMOR_TAU_S = 0.1  # [s] time constant of hand tremor

FIDGET_RATE = 2.0  # fidgets per minute of robot motion
FIDGET_AMPLITUDE_M = 0.12  # [m]
FIDGET_HOLD_S = (0.5, 1.5)  # [s] uniform range of the pause before moving back
FIDGET_KEEP_AWAY_M = 0.30  # [m] no fidget brings a joint nearer a gripper than this (people avoid the arm)

NOISE_SD_M = 0.006  # [m] head, neck, torso, shoulders, hips
LIMB_NOISE_SD_M = 0.008  # [m] elbows, knees
HAND_NOISE_SD_M = 0.015  # [m] hands, feet
NOISE_TAU_S = 0.4  # [s] time constant of the tracker's (smoothed) noise, per joint
NOISE_COMMON_SHARE = 0.75  # share of the trunk's noise variance common to all joints
NOISE_COMMON_TAU_S = 1.5  # [s] time constant of the common part

DROPOUT_PROBABILITY = 0.3  # per occlusion of head or torso by the robot's arm
DROPOUT_MEAN_S = 1.0  # [s]
DROPOUT_SD_S = 0.5  # [s]
DROPOUT_MIN_S = 0.2  # [s]
OCCLUSION_RADIUS_M = 0.10  # [m] how close to the line of sight the arm must pass

MOVING_SPEED_MPS = 0.05  # [m/s] ground truth "moving": some joint faster than this. A joint
# slower than the vision defaults' epsilon / gamma (4 cm / 0.6 s = 6.7 cm/s) cannot be seen moving by
# the paper's rule: the tail of a min-jerk move and a sub-epsilon shuffle are "still" to any tracker.

ROBOT_CLEARANCE_M = 0.35  # [m] no part of the trunk, legs or wheelchair comes closer to the base axis

FPS = 30.0  # [Hz] the Kinect's skeleton rate
