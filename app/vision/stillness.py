"""Stillness under a noisy tracker: the noise floor measured from the frames, and the tests it scales.

The stop test of the paper (app.vision.stop) and the stricter test before
the arm starts compare motion with fixed thresholds (epsilon 4 cm; 25 mm).
A tracker twice as noisy as the shipped default (Kinect v1 skeletons at
2-3 m) wanders by more than that on its own, so a still person never looks
still. Here the tests compare motion with what noise alone produces,
measured on the stream itself, on the filtered joints (app.vision.smoothing):

- **noise floor** per body part: a robust scale of the change of its
  (filtered) position over the stop window gamma, per axis:
  ``sigma = q25(|b_t - b_{t - gamma}|) / 0.3186`` (the 25th percentile of
  |N(0, s)| is 0.3186 s) over the last ``history_s``, sampled every
  ``sample_every`` frames. A low quantile, so that a person who moves for up
  to three quarters of the time does not raise it. Until ``min_history_s``
  of samples (8 s: the noise is correlated over seconds, and fewer samples
  misjudge it; a dropout keeps the floor) the floor is the prior, what the
  shipped 6 mm tracker measures: the thresholds are then the paper's, the
  least they can be. Before that, from ``early_s`` (0.5 s) on, the prior is
  scaled by the tracker's frame-to-frame jitter (the innovation of its
  noise, nearly independent from frame to frame, so 0.5-1 s of 18 trunk
  coordinates measures its scale) against the shipped tracker's
  (``prior_jitter_m``): a noisier tracker's noise is taken to be the shipped
  one's, larger, until the floor itself is measured and replaces it; never
  below the prior (a quieter tracker keeps the shipped thresholds until
  then). A still person behind a 12 mm tracker is judged still ~1 s into
  the stream, not after the 8 s the floor takes.
  The same for the *relative* position of each part (part minus the mean of
  the trunk joints) over the short lag ``onset_lag_s``.
- **paper's test**: epsilon per part = clip(k_eps sigma, epsilon, epsilon_max):
  the default epsilon while the tracker is as quiet as the shipped default
  (k_eps sigma < epsilon), raised with the noise up to ``epsilon_max``.
- **onset test**: a part whose position relative to the trunk changed by
  more than max(k_onset sigma_rel, onset_min_m) within ``onset_lag_s`` is
  moving at once, for gamma: the tracker's noise is largely common to the
  whole skeleton (it fits the body at once), so a part moving on its own (a
  head's 3 cm lean, an arm's raise) stands out of the noise well before it
  leaves an epsilon of 4-8 cm. A whole-body shift is seen by the paper's
  test alone. The part must also have moved in the world more than the
  trunk reference did: a real tracker's trunk joints slide as the arms move
  (the shoulders and hips of data/kinect2's chicken-wing gesture move 2-3 cm
  in 0.3 s while the head stays), which is no move of the head.
- **matched test** (a few centimetres under a noisy tracker): per part,
  the position of the unfiltered joints through a matched filter, the
  linear detector of most signal to noise for a displacement of a known
  shape in noise of a known correlation: a minimum-jerk move of
  ``move_s`` that started ``lead_s`` ago (the halt budget), seen against
  ``match_history_s`` of settled position before it, in first-order
  autoregressive noise of correlation time ``tau_s`` (what a skeleton
  tracker's smoothed noise is, app.simuser.noise). Each part has its move
  (:class:`MatchedMove`): the head a 0.3 s lean and each arm a 0.6 s raise,
  both relative to the trunk reference (the noise common to the skeleton
  cancels), and the torso the trunk reference itself in the world, a 0.6 s
  shift of the whole body in the common noise (1.5 s). Its weights sum to 0
  (the settled position cancels) and it has unit gain on that move, so its
  output is the move's size [m]; the part moves when the output's norm
  exceeds ``k`` of its own noise floor and ``min_m``. Its false-alarm rate
  is that of a chi with 3 degrees of freedom when that floor is right, so
  the floor's own error is what costs: the floor of a relative part (head,
  arms) is the filter's output sd in the noise model times the part's noise
  sd, measured from the part's frame-to-frame change (its sd is
  ``s sqrt(2 (1 - a))`` for AR(1) noise of sd ``s`` and coefficient ``a``,
  and it is nearly white: the median of 30 s of every frame's change, ~2700
  values, measures ``s`` to ~3 %, and a move of a second or two barely
  shifts it). The output's own 25th percentile, the floor before (~60
  independent values in 30 s of an output correlated over ~0.5 s, ~300 in
  the 12 s the bench's moves get: off by 10-20 %), stays as a guard (the
  floor is at least ``match_guard`` of it, in case the tracker's noise is
  not AR(1)) and is the torso's floor (the trunk in the world is a mixture
  of the 1.5 s common noise, the 0.4 s per-joint noise and the sway). Both
  arms are pooled, and the floor is never below the shipped tracker's.
  Measured on still streams at 12 mm: the head's matched test passed its
  4.25 floors in 7.8e-4 of the frames with the old floor (10 minutes),
  3.6e-4 with this one (20 minutes; a chi: 4.3e-4).
- **an arm's channel** is not the arm part (its centre of mass, 0.32
  shoulder + 0.46 elbow + 0.22 hand) but elbow and hand, each relative to
  the trunk reference and weighted by its share of a swing's displacement
  (``arm_swing``: an arm swung about the shoulder moves the elbow half as far
  as the hand) over its own noise variance, measured like the floor from its
  frame-to-frame change (both arms together): the whitened combination of
  most signal to noise for that move when the joints' noise is independent,
  scaled to read a swing as the arm part would. The shoulder moves little in
  a swing and brings its noise; a hand 2.5 times as noisy as the trunk gets
  less weight than the centre of mass gives it (at 12 mm: elbow 0.52, hand
  0.19, per axis 16 and 30 mm). It is seen against 2 s of settled position
  (``MatchedMove.history_s``; 1 s for the head and the trunk). On the 12 mm
  tracker the 12 cm hand raise reads 5.36 of its floor 12 frames in, where
  the centre of mass against 1 s read 5.06 (15 mm: 4.28 and 4.05; the late
  filter 7.7 and 7.0, 6.2 and 5.6); the floor is that of the combination,
  so the threshold keeps its false-alarm rate (still arms at 12 mm, 73
  minutes: over 4 floors in 1.2-1.4e-3 of the frames, the centre of mass
  1.1-1.3e-3, a chi 1.1e-3).
- **late matched test**: the matched test above must see a move within the
  halt budget, 12 frames after its start, when a 0.6 s raise is only 79 %
  done, so its output is the move's size extrapolated and the noise with
  it: on the simulated 12 mm tracker a 12 cm hand raise (the arm part
  ~5.4 cm: hands' noise 30 mm) is ~5.4 of its floor by then (the arm's
  channel above), at 15 mm ~4.3: at 15 mm below the threshold about as
  often as above. A move it misses was never seen at all,
  as epsilon is raised above the part's move by the noise (5 sigma, ~7 cm).
  A second filter per part (``late_lead_s``: the whole move and 0.6 s of
  settled position after it, 1.2 s after its start) sees the same raise at
  ~7.7 floors at 12 mm, ~6.2 at 15 mm: halted late instead of never (arm
  and trunk; the head's with a least threshold of 2.5 cm, as the
  chicken-wing trunk slide of data/kinect2 reads 2.0 cm in it).
  The relative parts have the same guard against a sliding trunk reference
  as the onset test.
- **pre-motion test**: the spread (peak to peak per axis) of each part over
  the engine's window, less what noise alone spreads in that window
  (``k_spread sigma``, in quadrature: independent sources add variances),
  must stay within the user's stillness tolerance. When the noise alone
  already spreads the head or torso wider than the tolerance, the tracker
  cannot show this person still: :attr:`PreMotion.too_noisy`, and the
  engine tells the operator (check the tracker, or a therapist raises the
  tolerance of a person with tremor).

Constants, set with ``python -m app bench stillness`` on the simulated
tracker (noise 6-15 mm) and on the Kinect v2 recordings of data/kinect2: a
still person's window deviation reaches ~4 sigma (max over 10 minutes),
its relative 0.2 s change ~4.5 sigma_rel, and one axis's 0.4 s spread
~2 sigma at the 95th percentile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from app.body.parts import BODY_PARTS, BodyState, check_part
from app.skeleton import JOINT_INDEX, SkeletonFrame
from app.vision.body_parts import FOREARM_HAND_MASS, UPPER_ARM_COM, UPPER_ARM_MASS

_NP = len(BODY_PARTS)
_TRUNK_JOINTS = ("neck", "torso", "left_shoulder", "right_shoulder", "left_hip", "right_hip")
_TRUNK = np.array([JOINT_INDEX[n] for n in _TRUNK_JOINTS])
_TRUNK_W = np.zeros(len(JOINT_INDEX))  # the trunk reference as one product: mean of the trunk joints
_TRUNK_W[_TRUNK] = 1.0 / len(_TRUNK)
_Q, _ZQ = 0.25, 0.3186  # quantile of |change| used, and its value for a unit normal
_ZQ50 = 0.6745  # the median of |N(0, 1)|
_Q_CHI3 = 1.1081 / math.sqrt(3.0)  # ... of the norm of 3 unit normals (chi, 3 dof), spread over 3 axes
_TRUNK_PARTS = np.array([BODY_PARTS.index("head"), BODY_PARTS.index("torso")])
_ARMS = np.array([BODY_PARTS.index("left_arm"), BODY_PARTS.index("right_arm")])
# the matched test's inputs: the parts, then each arm's elbow and hand (left, right)
_ARM_JOINTS = np.array([JOINT_INDEX[f"{side}_{j}"] for side in ("left", "right") for j in ("elbow", "hand")])
_N_IN = _NP + len(_ARM_JOINTS)
_FORE = FOREARM_HAND_MASS / (UPPER_ARM_MASS + FOREARM_HAND_MASS)
# the arm part's (centre of mass) share of the elbow's and the hand's displacement
_COM_EH = np.array([(1.0 - _FORE) * UPPER_ARM_COM + _FORE / 2, _FORE / 2])


@dataclass(frozen=True)
class MatchedMove:
    """A move the matched test is tuned to (module docstring), for one part."""

    move_s: float
    """Its duration [s] (minimum jerk)."""
    lead_s: float
    """It started this long ago [s]: the halt budget."""
    tau_s: float
    """Correlation time [s] of the tracker noise it is seen in."""
    k: float
    """Threshold [the output's noise floor]: chi (3 dof) above 4.25 with probability 4e-4 a frame,
    above 5.0 with 1.5e-5."""
    min_m: float
    """Least threshold [m]."""
    relative: bool = True
    """The part's position relative to the trunk reference; False: the trunk reference in the world."""
    k_prior: float | None = None
    """The threshold while the floor is the prior (None: ``k``): a guess, not a measure."""
    late_lead_s: float | None = None
    """A second filter for the same move seen whole, this long after its start [s] (None: none): a
    move that the budget's filter missed is still seen, late, where the raised epsilon never would."""
    k_late: float = 5.0
    """The second filter's threshold [its output's noise floor]."""
    late_min_m: float | None = None
    """The second filter's least threshold [m] (None: ``min_m``)."""
    history_s: float | None = None
    """Settled history [s] it compares with (None: ``StillnessSettings.match_history_s``)."""

    def late(self) -> MatchedMove | None:
        """The move as the second filter sees it (None without one)."""
        if self.late_lead_s is None:
            return None
        least = self.min_m if self.late_min_m is None else self.late_min_m
        return replace(
            self, lead_s=self.late_lead_s, k=self.k_late, k_prior=None, min_m=least, late_lead_s=None
        )


HEAD_LEAN = MatchedMove(
    move_s=0.3, lead_s=0.4, tau_s=0.4, k=4.25, min_m=0.02, late_lead_s=1.2, k_late=4.6, late_min_m=0.025
)
"""A lean of the head: k_match sigma is 11 mm on the shipped 6 mm tracker, 23 mm on a 12 mm one; on
the quieter Kinect v2 recordings (data/kinect2) a least threshold of 1 cm read the trunk's slide in
the chicken-wing gesture as a move of the head, 2 cm does not."""
ARM_RAISE = MatchedMove(
    move_s=0.6, lead_s=0.4, tau_s=0.4, k=4.7, k_prior=5.0, min_m=0.02, late_lead_s=1.2, history_s=2.0
)
"""An arm part's raise (the fidget's: 0.6 s), in the arm joints' own noise (0.4 s), seen against 2 s
of settled position (the 1 s of the others read the 12 cm hand raise ~2.5 % lower: the settled
position is then measured less well; the arm must have been stopped 1 s longer). A threshold of
4.7 floors (a chi, 3 dof, above it with probability 6e-5 a frame): with the floor measured from the
frame-to-frame change the still arms pass it as often as a chi would (5.0 when the floor was the
output's own quantile, which dipped now and then); the 12 cm hand raise reads ~5.4 floors by 12
frames at 12 mm (elbow and hand, 2 s), 52 of 60 within them (the centre of mass against 1 s: ~5.1,
48), ~4.3 at 15 mm, 30 of 60 (~4.0, 21).
Until the floor is measured (the prior: the shipped tracker's, scaled by the jitter) 5.0, as before:
3 s into a stream a still arm behind the shipped tracker read 4.9 of that prior twice (the fidget test
of tests/simuser/test_user.py, the modelled planning time of tests/engine/test_variants.py)."""
TRUNK_SHIFT = MatchedMove(
    move_s=0.6, lead_s=0.4, tau_s=1.5, k=4.6, min_m=0.02, relative=False, late_lead_s=1.2
)
"""A shift of the whole body (the fidget's: 0.6 s), in the noise common to the skeleton (1.5 s)."""


@dataclass(frozen=True)
class StillnessSettings:
    """Knobs of the noise-aware tests (module docstring)."""

    gamma_s: float = 0.6
    """The stop window [s] (the paper's gamma): the lag of the noise floor."""
    epsilon_m: float = 0.04
    """The paper's epsilon [m]: the least threshold of its test."""
    epsilon_max_m: float = 0.08
    """The most the noise may raise epsilon to [m]."""
    k_eps: float = 5.0
    """epsilon = k_eps sigma when that is above epsilon_m."""
    epsilon_rad: float = math.radians(10.0)
    """The paper's epsilon on orientations [rad]: the least threshold."""
    epsilon_max_rad: float = math.radians(25.0)
    """The most the noise may raise it to [rad]."""
    k_eps_rad: float = 6.0
    """epsilon_rad = k_eps_rad sigma_rad when that is above epsilon_rad."""
    onset_lag_s: float = 0.2
    """Lag [s] of the onset test."""
    k_onset: float = 5.0
    """Onset threshold in units of the relative noise floor."""
    onset_min_m: float = 0.012
    """Least onset threshold [m]."""
    match_history_s: float = 1.0
    """Settled history [s] the matched test compares with."""
    match_head: MatchedMove = field(default_factory=lambda: HEAD_LEAN)
    """The head's move the matched test is tuned to (a lean)."""
    match_arm: MatchedMove = field(default_factory=lambda: ARM_RAISE)
    """Each arm's (a raise)."""
    match_trunk: MatchedMove = field(default_factory=lambda: TRUNK_SHIFT)
    """The torso's: the trunk reference itself in the world (a shift of the whole body)."""
    match_settled_s: float = 1.0
    """The matched test watches a part the stop test has judged stopped this long [s]: right after a
    move its window holds the move (the steps back of data/kinect2's joints.csv held the head moving
    0.6 s longer)."""
    match_parts: tuple[str, ...] = BODY_PARTS
    """Parts the matched test judges. Each adds its false alarms (module docstring)."""
    match_guard: float = 0.8
    """A relative channel's floor is at least this share of its output's own measured scale: the
    innovations' floor relies on the noise being first-order autoregressive (module docstring)."""
    prior_sigma_match_m: tuple[float, ...] = (0.0026, 0.005, 0.006, 0.006)
    """The matched test's floor [m] per part before it is measured (the shipped 6 mm tracker's)."""
    arm_swing: tuple[float, float] | None = (0.5, 1.0)
    """The arms' matched test sees elbow and hand, each weighted by its share of a swing's
    displacement (elbow, hand: an arm swung about the shoulder) over its own noise variance, the
    combination of most signal to noise (module docstring); None: the arm part (centre of mass)."""
    prior_sigma_arm_m: tuple[float, float] = (0.0062, 0.0142)
    """Per-axis noise [m] of elbow and hand relative to the trunk reference before it is measured
    (the shipped 6 mm tracker's: elbows 8 mm, hands 15 mm, less the part common to the skeleton)."""

    early_s: float = 0.5
    """From this much stream [s] the prior is scaled by the measured frame-to-frame jitter."""
    prior_jitter_m: float = 0.0024
    """Frame-to-frame jitter [m] of the trunk joints of the shipped 6 mm tracker: the per-axis scale
    of their second difference."""
    k_spread: float = 1.4
    """Noise allowance of the pre-motion test [sigma]: noise alone spreads a part's widest axis
    over 0.4 s by 1.2-1.4 sigma (median), 2.2-2.5 sigma (95th percentile)."""
    history_s: float = 30.0
    """Trailing history [s] of the noise floor."""
    min_history_s: float = 8.0
    """Before this much history [s], the prior."""
    prior_sigma_m: float = 0.0065
    """Noise floor [m] before it is measured (the shipped 6 mm tracker's)."""
    prior_sigma_rel_m: tuple[float, ...] = (0.003, 0.002, 0.0045, 0.0045)
    """Relative noise floor [m] per part (BODY_PARTS order) before it is measured: what the
    shipped 6 mm tracker measures (an arm's joints are noisier than the trunk's)."""
    prior_sigma_rad: float = math.radians(1.0)
    """Orientation noise floor [rad] before it is measured."""
    sample_every: int = 3
    """Frames between noise-floor samples."""
    max_gap_s: float = 0.2
    """A longer gap between frames restarts the lags (no change is measured across a dropout)."""

    def matched_moves(self) -> tuple[MatchedMove, ...]:
        """The matched test's move per part, BODY_PARTS order."""
        by_part = {"head": self.match_head, "torso": self.match_trunk}
        return tuple(by_part.get(p, self.match_arm) for p in BODY_PARTS)


@dataclass(frozen=True)
class PreMotion:
    """The pre-motion test's verdict."""

    still: bool
    """Every part's spread, less noise, within the tolerance (and the tracker can show it)."""
    too_noisy: bool
    """Noise alone spreads the head or torso wider than the tolerance."""
    spread_m: float
    """Largest spread [m] of a part on one axis over the window."""
    noise_spread_m: float
    """What noise alone spreads the head or torso by [m]."""


class Stillness:
    """Noise floor and noise-scaled thresholds of one skeleton stream, fed filtered frames."""

    def __init__(self, settings: StillnessSettings | None = None, fps: float = 30.0):
        self.s = settings or StillnessSettings()
        self.fps = fps
        self._cap = int(math.ceil(max(self.s.gamma_s, 1.0) * fps * 2)) + 4
        n_hist = int(math.ceil(self.s.history_s * fps / self.s.sample_every))
        # |change| over gamma (filtered), onset lag (relative), angle, gamma (raw)
        self._hist = np.zeros((n_hist, 4, _NP, 3))
        self._n_hist = 0
        self._min_hist = int(self.s.min_history_s * fps / self.s.sample_every)
        self.sigma = np.full(_NP, self.s.prior_sigma_m)
        """Noise floor [m] per part: per-axis scale of the change over gamma."""
        self.sigma_rel = np.array(self.s.prior_sigma_rel_m, dtype=float)
        """Relative noise floor [m] per part over the onset lag."""
        self.sigma_raw = np.full(_NP, self.s.prior_sigma_m)
        """Noise floor [m] per part of the unfiltered positions."""
        self.sigma_rad = np.full(_NP, self.s.prior_sigma_rad)
        """Orientation noise floor [rad] per part: per-axis scale of the rotation over gamma."""
        self.version = 0
        """Counts the floor's updates: the thresholds change only when it does."""
        moves = self.s.matched_moves()
        # the matched test's channels: each part's filter for the budget, then the late ones
        chans = [(i, m) for i, m in enumerate(moves)]
        chans += [(i, late) for i, m in enumerate(moves) if (late := m.late()) is not None]
        self._c_part = np.array([i for i, _ in chans])
        hist_s = [self.s.match_history_s if m.history_s is None else m.history_s for _, m in chans]
        hs = [matched_filter(m, h_s, fps) for (_, m), h_s in zip(chans, hist_s, strict=True)]
        n_h = max(len(h) for h in hs)
        self._h = np.zeros((len(chans), n_h))  # per channel, oldest sample first; a shorter one padded with 0
        for c, h in enumerate(hs):
            self._h[c, n_h - len(h) :] = h
        self._match_mask = np.array([BODY_PARTS[i] in self.s.match_parts for i, _ in chans])
        self._match_rel = np.array([m.relative for _, m in chans])
        self._match_k_measured = np.array([m.k for _, m in chans])
        self._match_k_prior = np.array([m.k if m.k_prior is None else m.k_prior for _, m in chans])
        self._match_min = np.array([m.min_m for _, m in chans])
        # the two arms' channels of each filter, whose floor is measured together
        self._arm_pairs = [
            np.array([c, c + 1])
            for c in range(len(chans) - 1)
            if (self._c_part[c], self._c_part[c + 1]) == tuple(_ARMS)
        ]
        # a late channel's window reaches further back: the part must have been stopped that much longer
        self._match_settled = (
            np.array([m.lead_s - moves[i].lead_s + h_s for (i, m), h_s in zip(chans, hist_s, strict=True)])
            - self.s.match_history_s
            + self.s.match_settled_s
        )
        # the prior per channel: the part's, scaled by how much noisier the channel's output is
        gain = np.array([_output_sd(h, m.tau_s, fps) for h, (_, m) in zip(hs, chans, strict=True)])
        self._prior_match = np.array(self.s.prior_sigma_match_m, dtype=float)[self._c_part] * (
            gain / gain[self._c_part]
        )
        # a relative channel's floor from its part's frame-to-frame change (module docstring): of an
        # AR(1) noise of coefficient a and sd s its sd is s sqrt(2 (1 - a)), nearly white
        a = np.array([math.exp(-1.0 / (fps * m.tau_s)) for m in moves])
        self._innov_gain = gain / np.sqrt(2.0 * (1.0 - a[self._c_part]))
        self._arm_chans = np.flatnonzero(np.isin(self._c_part, _ARMS))
        self._W = np.zeros((len(chans), _N_IN))  # per channel, its inputs' weights
        self._W[np.arange(len(chans)), self._c_part] = 1.0
        self._set_arm_weights(np.array(self.s.prior_sigma_arm_m, dtype=float))
        self.sigma_match = self._prior_match.copy()
        """(channels,) noise floor [m] of the matched test's outputs (per axis; both arms alike): each
        part's filter for the budget (BODY_PARTS order), then the late filters'."""
        ring = np.arange(n_h)
        # _w[i]: (slot, channel) the weights by ring slot when the newest sample is in slot i (its age
        # (i - slot) mod n)
        self._w = self._h[:, n_h - 1 - ((ring[:, None] - ring[None, :]) % n_h)].transpose(1, 2, 0)
        n_jit = int(self.s.min_history_s * fps)
        self._jitter = np.zeros((n_jit, len(_TRUNK) * 3))  # |frame-to-frame change| of the trunk joints
        self._n_jitter = 0
        self._hist_y = np.zeros((n_hist, len(chans), 3))  # |matched output| per channel and axis
        # frame-to-frame change of each input's relative position, every frame (nearly independent)
        self._hist_e = np.full((int(self.s.history_s * fps), _N_IN, 3), np.nan)
        self._n_e = 0
        self.reset()

    def reset(self) -> None:
        """Forget the recent frames (the noise floor's history stays: the tracker is the same)."""
        self._t = np.full(self._cap, -np.inf)
        self._pos = np.zeros((self._cap, _NP, 3))
        self._rel = np.zeros((self._cap, _NP, 3))
        self._quat = np.zeros((self._cap, _NP, 4))
        self._raw = np.zeros((self._cap, _NP, 3))
        self._i = -1
        self._n = 0
        self._frames = 0
        self._onset_until = np.full(_NP, -np.inf)
        n_h = self._h.shape[1]
        self._m_rel = np.zeros((n_h, _N_IN, 3))  # ring of the unfiltered inputs relative to the trunk
        self._m_ref = np.zeros((n_h, 3))  # ... and of the trunk reference in the world
        self._m_i, self._m_n = -1, 0
        self._last_raw: list[np.ndarray] = []  # the two previous frames' unfiltered trunk joints
        self._y_match: np.ndarray | None = None  # |matched output| at this frame, per channel and axis
        self._stopped_since = np.full(_NP, np.inf)  # since when the stop test has judged each part stopped

    # ------------------------------------------------------------------ feeding
    def update(
        self,
        frame: SkeletonFrame,
        body: BodyState,
        raw: BodyState | None = None,
        raw_frame: SkeletonFrame | None = None,
        stopped: np.ndarray | None = None,
    ) -> np.ndarray:
        """Add one filtered frame and its body parts (and the unfiltered parts and joints, and which
        parts the stop test judged stopped at the previous frame: the matched test watches a part
        that has been stopped for its whole window); (4,) bool: parts the onset or the matched test
        sees moving."""
        t = float(body.t)
        if self._n and t - self._t[self._i] > self.s.max_gap_s:
            self.reset()
        raw_joints = frame.joints if raw_frame is None else raw_frame.joints
        raw_pos = None if raw is None else np.array([raw.parts[p].position for p in BODY_PARTS])
        if stopped is not None:
            st = np.asarray(stopped, dtype=bool)
            self._stopped_since = np.where(st, np.minimum(self._stopped_since, t), np.inf)
        matched = self._matched(
            raw_pos if raw_pos is not None else np.array([body.parts[p].position for p in BODY_PARTS]),
            raw_joints,
        )
        if matched is not None:
            if stopped is not None:
                # settled over the whole window: after a move the filter would read the move itself
                matched &= self._stopped_since[self._c_part] <= t - self._match_settled
            matched = np.bincount(self._c_part, weights=matched, minlength=_NP) > 0  # per part
        self._feed_jitter(raw_joints[_TRUNK])
        pos = np.array([body.parts[p].position for p in BODY_PARTS])
        quat = np.array([body.parts[p].quat for p in BODY_PARTS])
        ref = _TRUNK_W @ frame.joints
        self._i = (self._i + 1) % self._cap
        self._t[self._i], self._pos[self._i], self._rel[self._i] = t, pos, pos - ref
        self._quat[self._i] = quat
        self._raw[self._i] = pos if raw_pos is None else raw_pos
        self._n = min(self._n + 1, self._cap)
        self._frames += 1
        onset = np.zeros(_NP, dtype=bool)
        j_on = self._at(t - self.s.onset_lag_s)
        if j_on is not None:
            d_rel = self._rel[self._i] - self._rel[j_on]
            thr = np.maximum(self.s.k_onset * self.sigma_rel, self.s.onset_min_m)
            d_abs = pos - self._pos[j_on]
            d_ref = d_abs - d_rel  # how far the trunk reference itself moved (the same for every part)
            # the part moved on its own, and more than the reference did: a real tracker's trunk
            # joints slide as the arms move (Kinect v2, data/kinect2), which is no move of the head
            d = np.stack((d_rel, d_abs, d_ref))
            sq = np.einsum("kij,kij->ki", d, d)
            fired = (sq[0] > thr * thr) & (sq[1] > sq[2])
            if matched is not None:
                fired |= matched
            self._onset_until[fired] = t + self.s.gamma_s
            onset = self._onset_until >= t
            if self._frames % self.s.sample_every == 0:
                j_g = self._at(t - self.s.gamma_s)
                if j_g is not None:
                    dots = np.abs(np.einsum("ij,ij->i", quat, self._quat[j_g]))
                    angle = 2.0 * np.arccos(np.minimum(dots, 1.0))  # (4,) rotation over gamma [rad]
                    # a rotation's angle is the norm of its 3 small per-axis angles: spread it alike
                    d_raw = np.abs(self._raw[self._i] - self._raw[j_g])
                    d_abs = np.abs(pos - self._pos[j_g])
                    y = (
                        self._y_match
                        if self._y_match is not None
                        else np.full(self._hist_y.shape[1:], np.nan)
                    )
                    self._sample(d_abs, np.abs(d_rel), angle / math.sqrt(3.0), d_raw, y)
        elif matched is not None:
            self._onset_until[matched] = t + self.s.gamma_s
            onset = self._onset_until >= t
        return onset

    def _matched(self, pos: np.ndarray, joints: np.ndarray) -> np.ndarray | None:
        """Feed the matched test one frame's unfiltered parts and joints; (channels,) bool: the
        channels that see their part moving (None until the window is full)."""
        n_h = self._h.shape[1]
        ref = _TRUNK_W @ joints
        self._m_i = (self._m_i + 1) % n_h
        self._m_rel[self._m_i, :_NP], self._m_rel[self._m_i, _NP:] = pos - ref, joints[_ARM_JOINTS] - ref
        self._m_ref[self._m_i] = ref
        self._m_n = min(self._m_n + 1, n_h)
        self._y_match = None
        prev = self._m_rel[(self._m_i - 1) % n_h]
        if self._m_n >= 2:
            self._hist_e[self._n_e % len(self._hist_e)] = self._m_rel[self._m_i] - prev
            self._n_e += 1
        if self._m_n < n_h:
            return None
        w = self._w[self._m_i]
        y_in = np.einsum("kc,kij->cij", w, self._m_rel)  # (channels, inputs, 3): every input, every filter
        y_rel = np.einsum("ci,cij->cj", self._W, y_in)  # (channels, 3) the displacement seen [m]
        y_ref = w.T @ self._m_ref  # the trunk reference's own (through each channel's weights)
        y_abs = y_rel + y_ref
        rel = self._match_rel
        y = np.where(rel[:, None], y_rel, y_ref)
        self._y_match = np.abs(y)
        k = self._match_k_measured if self.measured else self._match_k_prior
        thr = np.maximum(k * self.sigma_match, self._match_min)
        moved: np.ndarray = (np.einsum("ij,ij->i", y, y) > thr * thr) & self._match_mask
        if (moved & rel).any():  # a part moved more in the world than the trunk reference did
            own = np.einsum("ij,ij->i", y_abs, y_abs) > np.einsum("ij,ij->i", y_ref, y_ref)
            moved &= own | ~rel
        return moved

    def _feed_jitter(self, trunk: np.ndarray) -> None:
        """Until the floor is measured: scale the prior by the trunk joints' frame-to-frame jitter,
        their second difference (a move at a steady speed cancels in it: a slow turn is no jitter)."""
        last = self._last_raw
        self._last_raw = [*last[-1:], trunk.copy()]
        if self.measured or len(last) < 2:
            return
        self._jitter[self._n_jitter % len(self._jitter)] = np.abs(trunk - 2.0 * last[1] + last[0]).ravel()
        self._n_jitter += 1
        n_early = int(self.s.early_s * self.fps)
        if self._n_jitter >= n_early and self._n_jitter % 5 == 0:
            h = self._jitter[: min(self._n_jitter, len(self._jitter))]
            # never below the prior: a quieter tracker keeps the shipped thresholds until measured
            scale = max(1.0, float(np.quantile(h, _Q)) / _ZQ / self.s.prior_jitter_m)
            s = self.s
            self.sigma = np.full(_NP, s.prior_sigma_m * scale)
            self.sigma_raw = self.sigma.copy()
            self.sigma_rel = np.array(s.prior_sigma_rel_m) * scale
            self.sigma_rad = np.full(_NP, s.prior_sigma_rad * scale)
            self.sigma_match = self._prior_match * scale
            self.version += 1

    def _at(self, t_lag: float) -> int | None:
        """Ring index of the newest sample at or before ``t_lag``, if it is within a frame of it."""
        ts = self._t
        older = ts <= t_lag + 1e-6
        if not older.any():
            return None
        j = int(np.argmax(np.where(older, ts, -np.inf)))
        return j if t_lag - ts[j] <= 1.0 / self.fps + 1e-6 else None

    def _sample(
        self,
        d_abs: np.ndarray,
        d_rel: np.ndarray,
        angle: np.ndarray,
        d_raw: np.ndarray,
        y: np.ndarray,
    ) -> None:
        k = self._n_hist % len(self._hist)
        self._hist[k] = (d_abs, d_rel, np.repeat(angle[:, None], 3, axis=1), d_raw)
        self._hist_y[k] = y
        self._n_hist += 1
        if self._n_hist >= self._min_hist and self._n_hist % 5 == 0:
            n = min(self._n_hist, len(self._hist))
            h = self._hist[:n]
            q = np.quantile(h.transpose(1, 2, 0, 3).reshape(4, _NP, -1), _Q, axis=2)  # (kind, part)
            self.sigma, self.sigma_rel, self.sigma_raw = q[0] / _ZQ, q[1] / _ZQ, q[3] / _ZQ
            ym = self._hist_y[:n].transpose(1, 0, 2).reshape(len(self._c_part), -1)  # NaN: window not full
            if np.isfinite(ym).any():
                # both arms' samples together: a quantile of ~60 independent samples (30 s of an output
                # correlated over ~0.5 s) is off by ~20 %, enough to put a 4.6 floor threshold at 3.7
                # (so are its three axes); never below the shipped tracker's, as the prior's scaling
                qm = np.nanquantile(ym, _Q, axis=1)
                for pair in self._arm_pairs:
                    qm[pair] = np.nanquantile(ym[pair], _Q)
                floor = qm / _ZQ
                if np.isfinite(self._hist_e).any():
                    qe = self._innovation_floor()
                    innov = qe[self._c_part] / _ZQ50 * self._innov_gain
                    rel = self._match_rel
                    floor[rel] = np.maximum(innov[rel], self.s.match_guard * floor[rel])
                self.sigma_match = np.maximum(floor, self._prior_match)
            self.sigma_rad = q[2] / _Q_CHI3
            self.version += 1

    def _innovation_floor(self) -> np.ndarray:
        """(parts,) the per-axis scale of each part's frame-to-frame change relative to the trunk
        (an arm's: of the combination its matched test sees, both arms together); the median: ~1000
        samples of 30 s measure it to ~3 % (the 25th percentile of the 300 sampled every third frame:
        ~10 %). Sets the arms' weights of elbow and hand from their own."""
        e = np.abs(self._hist_e)
        qe: np.ndarray = np.nanquantile(e[:, :_NP].transpose(1, 0, 2).reshape(_NP, -1), 0.5, axis=1)
        if self.s.arm_swing is None:
            qe[_ARMS] = np.nanquantile(e[:, _ARMS], 0.5)
            return qe
        eh = e[:, _NP:].reshape(len(e), 2, 2, 3)  # (frame, side, elbow/hand, axis)
        sd = np.nanquantile(eh.transpose(2, 0, 1, 3).reshape(2, -1), 0.5, axis=1) / _ZQ50
        w = self._set_arm_weights(sd)
        comb = np.einsum("j,ksja->ksa", w, self._hist_e[:, _NP:].reshape(len(e), 2, 2, 3))
        qe[_ARMS] = np.nanquantile(np.abs(comb), 0.5)
        return qe

    def _set_arm_weights(self, sd: np.ndarray) -> np.ndarray:
        """The arms' matched channels' weights of elbow and hand from their noise ``sd`` (per axis):
        a swing's share over the variance, scaled to read a swing as the arm part does; (2,)."""
        if self.s.arm_swing is None:
            return _COM_EH
        s = np.array(self.s.arm_swing, dtype=float)
        if not (np.isfinite(sd).all() and (sd > 0).all()):  # not measured (a noiseless stream): as they were
            return self._W[self._arm_chans[0], _NP : _NP + 2].copy() if len(self._arm_chans) else _COM_EH
        w: np.ndarray = s / (sd * sd)
        w *= (_COM_EH @ s) / (w @ s)
        for c in self._arm_chans:
            side = int(np.flatnonzero(self._c_part[c] == _ARMS)[0])
            self._W[c, :] = 0.0
            self._W[c, _NP + 2 * side : _NP + 2 * side + 2] = w
        return w

    def adopt_floor(self, other: Stillness) -> None:
        """Start from the noise floor another stream of the same tracker measured (and go on
        measuring): an episode after the first need not wait ``min_history_s`` for it."""
        shapes = (self._hist.shape, self._hist_y.shape, self._hist_e.shape)
        if (other._hist.shape, other._hist_y.shape, other._hist_e.shape) != shapes:
            return  # other settings: that floor does not fit
        self._hist[:], self._hist_y[:], self._hist_e[:] = other._hist, other._hist_y, other._hist_e
        self._n_e = other._n_e
        self._n_hist = other._n_hist
        self.sigma, self.sigma_rel = other.sigma.copy(), other.sigma_rel.copy()
        self.sigma_raw, self.sigma_rad = other.sigma_raw.copy(), other.sigma_rad.copy()
        self.sigma_match = other.sigma_match.copy()
        self._W = other._W.copy()
        self.version += 1

    # ------------------------------------------------------------------ verdicts
    @property
    def measured(self) -> bool:
        """Whether the noise floor has been measured (else it is the prior)."""
        return self._n_hist >= self._min_hist

    @property
    def epsilon_m(self) -> np.ndarray:
        """(4,) the paper's epsilon per part [m], raised with the noise."""
        return np.clip(self.s.k_eps * self.sigma, self.s.epsilon_m, self.s.epsilon_max_m)

    @property
    def epsilon_raw_m(self) -> np.ndarray:
        """(4,) epsilon per part [m] for the unfiltered positions (their own noise floor)."""
        return np.clip(self.s.k_eps * self.sigma_raw, self.s.epsilon_m, self.s.epsilon_max_m)

    @property
    def epsilon_rad(self) -> np.ndarray:
        """(4,) the paper's orientation epsilon per part [rad], raised with the noise."""
        return np.clip(self.s.k_eps_rad * self.sigma_rad, self.s.epsilon_rad, self.s.epsilon_max_rad)

    @property
    def noise_m(self) -> float:
        """The tracker's noise [m]: the mean floor of head and torso."""
        return float(self.sigma[_TRUNK_PARTS].mean())

    def part_noise_m(self, part: str) -> float:
        """One part's noise floor [m]: per axis, of the change of its filtered position over gamma."""
        return float(self.sigma[BODY_PARTS.index(check_part(part))])

    def pre_motion(self, window_s: float, tolerance_m: float) -> PreMotion:
        """Are the parts still within ``tolerance_m`` beyond noise over the last ``window_s``?"""
        if self._n < 2:
            return PreMotion(False, False, math.inf, 0.0)
        t = self._t[self._i]
        recent = self._t >= t - window_s - 1e-6
        p = self._pos[recent]
        spread = np.ptp(p, axis=0).max(axis=1)  # (4,) largest axis spread per part
        noise = self.s.k_spread * self.sigma
        excess = np.sqrt(np.maximum(spread**2 - noise**2, 0.0))
        too_noisy = bool(noise[_TRUNK_PARTS].mean() > tolerance_m)
        still = bool(len(p) >= 2 and (excess <= tolerance_m).all() and not too_noisy)
        return PreMotion(still, too_noisy, float(spread.max()), float(noise[_TRUNK_PARTS].mean()))


def matched_filter(move: MatchedMove, history_s: float, fps: float) -> np.ndarray:
    """The matched test's weights for ``move`` after ``history_s`` of settled position, oldest sample
    first (module docstring): h = S^-1 (m - lambda 1) for the move's shape m so far and the noise's
    correlation S, lambda so that sum(h) = 0, scaled so h . m = 1 (it reads the whole move's size
    when it is as far as the shape; a move longer than its lead is seen part of the way)."""
    n_move = max(1, round(move.move_s * fps))
    n_lead = max(1, round(move.lead_s * fps))
    n = round(history_s * fps) + n_lead
    k = np.arange(n)
    cov = _ar1_cov(n, move.tau_s, fps)
    u = np.clip((k - (n - n_lead)) / n_move, 0.0, 1.0)
    m = u**3 * (10 - 15 * u + 6 * u * u)  # minimum jerk, 0 before the move, 1 after
    ci_m, ci_1 = np.linalg.solve(cov, m), np.linalg.solve(cov, np.ones(n))
    h: np.ndarray = ci_m - (ci_m.sum() / ci_1.sum()) * ci_1
    return h / float(h @ m)


def _ar1_cov(n: int, tau_s: float, fps: float) -> np.ndarray:
    """The correlation of ``n`` samples of first-order autoregressive noise of correlation time ``tau_s``."""
    k = np.arange(n)
    cov: np.ndarray = math.exp(-1.0 / (fps * tau_s)) ** np.abs(k[:, None] - k[None, :])
    return cov


def _output_sd(h: np.ndarray, tau_s: float, fps: float) -> float:
    """The sd of the output of the matched filter ``h`` in its own noise model (correlation time
    ``tau_s``), per unit of the noise's sd."""
    return float(np.sqrt(h @ _ar1_cov(len(h), tau_s, fps) @ h))
