"""The per-frame vision pipeline: validate -> world -> body parts -> stop detection.

Stop detection runs on filtered joints (app.vision.smoothing) with thresholds
scaled by the noise floor measured from the stream (app.vision.stillness);
``VisionUpdate.body`` stays the unfiltered body parts (instantiation and the
expectations use the tracker's latest joints). ``VisionSettings(filter_alpha=None,
stillness=None)`` is the paper's rule on raw frames.

Rejected frames stop at the first step: they are counted by reason
(``rejected``) and never reach the body parts, the stop detector, planning
or learning. Valid frames also feed the watchdog; ``tick(now)`` lets it
report a lost tracker when frames stop coming.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from app.body.parts import BODY_PARTS, BodyState
from app.skeleton import SkeletonFrame
from app.vision.body_parts import MIN_CONFIDENCE, body_state
from app.vision.camera import CameraModel, load_camera
from app.vision.frames import MAX_TIME_JUMP_S, FrameRejected, FrameValidator, TrackerRange
from app.vision.smoothing import DEFAULT_ALPHA, JointFilter
from app.vision.stillness import PreMotion, Stillness, StillnessSettings
from app.vision.stop import USER, StopDetector, StopTransition
from app.vision.watchdog import TrackerEvent, Watchdog

RawFrame = dict[str, Any] | str | bytes | SkeletonFrame
"""A frame as a source delivers it: parsed JSON, JSON text, or an already built frame."""


@dataclass(frozen=True)
class VisionSettings:
    """The vision module's knobs (see app.vision.stop for the defaults' reasons)."""

    gamma_s: float = 0.6
    """Stop window gamma [s]."""
    epsilon_m: float = 0.04
    """Stop threshold on positions [m]."""
    epsilon_rad: float = math.radians(10.0)
    """Stop threshold on orientations [rad]."""
    confirm_s: float = 0.1
    """How long the stop condition must hold before "stopped" [s]."""
    max_gap_s: float = 0.2
    """Longest gap between samples inside a stop window [s]."""
    min_confidence: float = MIN_CONFIDENCE
    """Joints below this confidence are not trusted by the body parts."""
    watchdog_timeout_s: float = 0.1
    """No valid frame for this long [s] -> "tracker_lost"."""
    tracker_range: TrackerRange = field(default_factory=TrackerRange)
    """Where joints may be, per frame."""
    max_time_jump_s: float = MAX_TIME_JUMP_S
    """Longest step of ``t`` [s] between accepted frames (app.vision.frames ``time_jump``)."""
    filter_alpha: float | None = DEFAULT_ALPHA
    """Position gain of the joint filter the stop tests see; None: raw joints."""
    stillness: StillnessSettings | None = field(default_factory=StillnessSettings)
    """Noise-scaled stop thresholds; None: the fixed epsilon."""

    def stillness_settings(self) -> StillnessSettings:
        """The noise-aware tests' settings, with this pipeline's gamma, epsilon and gap."""
        assert self.stillness is not None
        return replace(
            self.stillness,
            gamma_s=self.gamma_s,
            epsilon_m=self.epsilon_m,
            epsilon_rad=self.epsilon_rad,
            max_gap_s=self.max_gap_s,
        )

    def stop_detector(self) -> StopDetector:
        return StopDetector(self.gamma_s, self.epsilon_m, self.epsilon_rad, self.max_gap_s, self.confirm_s)


@dataclass(frozen=True)
class VisionUpdate:
    """What one raw frame changed."""

    frame: SkeletonFrame | None
    """The accepted frame, in world; None if rejected."""
    rejected: str | None
    """Rejection reason (app.vision.frames.REASONS), or None."""
    detail: str | None
    """Why it was rejected, for people."""
    body: BodyState | None
    """Body parts of the accepted frame; None if rejected."""
    transitions: tuple[StopTransition, ...] = ()
    """Stopped/moving changes this frame caused."""
    tracker_events: tuple[TrackerEvent, ...] = ()
    """"tracker_back" when this frame ended a loss."""


class VisionPipeline:
    """One skeleton stream's vision state."""

    def __init__(self, camera: CameraModel | None = None, settings: VisionSettings | None = None):
        self.camera = camera if camera is not None else load_camera()
        self.settings = settings or VisionSettings()
        self.validator = FrameValidator(self.settings.tracker_range, self.settings.max_time_jump_s)
        self.stop = self.settings.stop_detector()
        self.watchdog = Watchdog(self.settings.watchdog_timeout_s)
        s = self.settings
        self.filter = JointFilter(s.filter_alpha, s.min_confidence, s.max_gap_s) if s.filter_alpha else None
        self.stillness = Stillness(s.stillness_settings()) if s.stillness is not None else None
        # the paper's test on the raw positions too (orientation left to the filtered test): the
        # filter's onset lag must not delay a halt beyond what the raw joints show
        self.stop_raw = (
            StopDetector(s.gamma_s, s.epsilon_m, math.pi * 0.999, s.max_gap_s, s.confirm_s)
            if self.filter is not None and self.stillness is not None
            else None
        )
        self.frame: SkeletonFrame | None = None
        self.body: BodyState | None = None
        self.still_body: BodyState | None = None
        """Body parts of the filtered joints: what the stop tests judge."""
        self._reanchored = 0
        self._floor_version = -1  # the noise floor's version the stop thresholds were set from

    @property
    def rejected(self) -> dict[str, int]:
        """Rejected frames by reason."""
        return self.validator.rejected

    @property
    def accepted(self) -> int:
        return self.validator.accepted

    @property
    def stats(self) -> dict[str, Any]:
        """The counts for the console: accepted, rejected by reason, clock jumps believed."""
        v = self.validator
        return {"accepted": v.accepted, "rejected": dict(v.rejected), "reanchored": v.reanchored}

    def is_stopped(self, part: str = USER) -> bool:
        return self.stop.is_stopped(part)

    def process(self, raw: RawFrame, t_received: float | None = None) -> VisionUpdate:
        """Run one frame through the pipeline; ``t_received`` [s] is the watchdog's clock (default: t)."""
        try:
            frame = self.validator.validate(raw)
        except FrameRejected as e:
            return VisionUpdate(None, e.reason, e.detail, None)
        if self.validator.reanchored != self._reanchored:  # the stream's clock jumped: a new history
            self._reanchored = self.validator.reanchored
            self.stop, self.body = self.settings.stop_detector(), None
            self._floor_version = -1  # its thresholds from the floor again
        world = self.camera.to_world(frame)
        body = body_state(world, self.body, self.settings.min_confidence)
        if self.filter is not None:
            smooth = self.filter.update(world)
            still_body = body_state(smooth, self.still_body, self.settings.min_confidence)
        else:
            smooth, still_body = world, body
        moving = None
        if self.stillness is not None:
            stopped = np.array([self.stop.is_stopped(p) for p in BODY_PARTS])
            moving = self.stillness.update(smooth, still_body, body, world, stopped)
            if self.stillness.version != self._floor_version:  # the floor changed: new thresholds
                self._floor_version = self.stillness.version
                self.stop.set_thresholds(self.stillness.epsilon_m, self.stillness.epsilon_rad)
                if self.stop_raw is not None:
                    self.stop_raw.set_thresholds(self.stillness.epsilon_raw_m, np.full(4, math.pi * 0.999))
            if self.stop_raw is not None:
                self.stop_raw.update(body)
                moving = moving | ~np.array(self.stop_raw.holds)
        transitions = self.stop.update(still_body, moving)
        events = self.watchdog.feed(world.t if t_received is None else t_received)
        self.frame, self.body, self.still_body = world, body, still_body
        return VisionUpdate(world, None, None, body, tuple(transitions), tuple(events))

    def tick(self, now: float) -> list[TrackerEvent]:
        """The clock reached ``now`` [s]: the watchdog's events."""
        return self.watchdog.tick(now)

    def adopt_noise_floor(self, other: VisionPipeline) -> None:
        """Take the noise floor ``other`` measured on the same tracker (the previous episode's)."""
        if self.stillness is not None and other.stillness is not None and other.stillness.measured:
            self.stillness.adopt_floor(other.stillness)

    @property
    def noise_m(self) -> float | None:
        """The tracker's measured noise [m] (head and torso), or None without the noise-aware tests."""
        return self.stillness.noise_m if self.stillness is not None else None

    def noise_floor_m(self, part: str) -> float | None:
        """One body part's noise floor [m] (per axis, over gamma, as :attr:`noise_m`), or None without
        the noise-aware tests."""
        return self.stillness.part_noise_m(part) if self.stillness is not None else None

    def pre_motion(self, window_s: float, tolerance_m: float) -> PreMotion | None:
        """The pre-motion stillness test on the filtered parts, or None without the noise-aware tests."""
        return self.stillness.pre_motion(window_s, tolerance_m) if self.stillness is not None else None
