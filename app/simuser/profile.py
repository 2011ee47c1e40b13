"""User profiles: who the simulated user is, read from TOML under ``models/users/``.

A profile names a body (height, standing or seated), a default start
placement, hidden limits (``limits = ["head.x > 0.9"]``) and how the person
behaves: reaction time, speeds, tremor, fidgeting, compliance, tracking
dropouts and sensor noise. Every behaviour field has a default from
:mod:`app.simuser.calibration` (where the numbers come from is written
there). A profile may start with ``extends = "other.toml"`` (a path relative
to its own folder) and then override fields; tables are merged key by key.

Every problem is a :class:`ConfigError` naming the file, the field and what
is valid: unknown fields, wrong types, values out of range, malformed limits
or limits on unknown body parts or axes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from app.body.person import MAX_HEIGHT, MIN_HEIGHT, Placement
from app.errors import ConfigError, InvalidInputError
from app.paths import MODELS_DIR
from app.simuser import calibration as cal
from app.simuser.limits import LIMIT_SYNTAX, Limit, parse_limit
from app.tomlfile import read_toml

USERS_DIR = MODELS_DIR / "users"


@dataclass(frozen=True)
class _Field:
    kind: type
    default: object
    lo: float | None = None
    hi: float | None = None
    doc: str = ""

    def in_range(self, v: float) -> bool:
        """``v`` finite and in [lo, hi] (a number field's range)."""
        assert self.lo is not None and self.hi is not None, "a number field has a range"
        return math.isfinite(v) and self.lo <= v <= self.hi


# Dotted TOML key -> type, default, range [lo, hi]. The single source of the schema.
SCHEMA: dict[str, _Field] = {
    "name": _Field(str, None, doc="short name of the person"),
    "description": _Field(str, "", doc="free text"),
    "height_m": _Field(float, None, MIN_HEIGHT, MAX_HEIGHT, "body height [m]"),
    "seated": _Field(bool, False, doc="seated in a wheelchair"),
    "limits": _Field(list, [], doc=f"hidden limits, each {LIMIT_SYNTAX}"),
    "start.x": _Field(float, cal.START_X, 0.35, 5.0, "[m] distance in front of the robot"),
    "start.y": _Field(float, 0.0, -3.0, 3.0, "[m] towards the robot's left"),
    "start.yaw_deg": _Field(float, 0.0, -180.0, 180.0, "[deg] 0 faces the robot, + turned left"),
    "reaction.mean_s": _Field(float, cal.REACTION_MEAN_S, 0.0, 30.0, "[s] screen to first motion"),
    "reaction.sd_s": _Field(float, cal.REACTION_SD_S, 0.0, 10.0, "[s] spread of the reaction time"),
    "speed.walking_mps": _Field(float, cal.WALKING_MPS, 0.05, 2.0, "[m/s] mean speed of a step"),
    "speed.turning_dps": _Field(float, cal.TURNING_DPS, 5.0, 360.0, "[deg/s] mean turning speed"),
    "speed.arm_mps": _Field(float, cal.ARM_MPS, 0.05, 3.0, "[m/s] mean speed of an arm part"),
    "speed.min_move_s": _Field(float, cal.MIN_MOVE_S, 0.2, 10.0, "[s] shortest voluntary move"),
    "accuracy_sd": _Field(float, cal.ACCURACY_SD, 0.0, 0.5, "relative error of a requested amount"),
    "compliance": _Field(float, 1.0, 0.0, 1.0, "probability of following a request"),
    "tremor_m": _Field(float, cal.TREMOR_M, 0.0, 0.05, "[m] sd of postural sway and hand tremor"),
    "fidget.rate_per_min": _Field(float, cal.FIDGET_RATE, 0.0, 60.0, "fidgets per minute of robot motion"),
    "fidget.amplitude_m": _Field(float, cal.FIDGET_AMPLITUDE_M, 0.0, 0.5, "[m] size of one fidget"),
    "tracking.noise_sd_m": _Field(float, cal.NOISE_SD_M, 0.0, 0.2, "[m] joint noise sd, trunk and head"),
    "tracking.limb_noise_sd_m": _Field(float, cal.LIMB_NOISE_SD_M, 0.0, 0.2, "[m] elbows, knees"),
    "tracking.hand_noise_sd_m": _Field(float, cal.HAND_NOISE_SD_M, 0.0, 0.2, "[m] hands, feet"),
    "tracking.dropout_probability": _Field(
        float, cal.DROPOUT_PROBABILITY, 0.0, 1.0, "chance that an occlusion loses the person"
    ),
    "tracking.dropout_mean_s": _Field(float, cal.DROPOUT_MEAN_S, 0.0, 30.0, "[s] mean length of a dropout"),
    "tracking.dropout_sd_s": _Field(float, cal.DROPOUT_SD_S, 0.0, 30.0, "[s] spread of its length"),
}
_TABLES = sorted({k.split(".")[0] for k in SCHEMA if "." in k})


@dataclass(frozen=True)
class UserProfile:
    """A simulated person: body, hidden limits and behaviour (see SCHEMA for units)."""

    name: str
    """Short name, e.g. "tall_wheelchair"."""
    height_m: float
    """Body height [m]."""
    seated: bool = False
    """Seated in a wheelchair (its boxes join the occupancy grid)."""
    start: Placement = Placement(cal.START_X, 0.0, 0.0)
    """Default start placement in world (callers may override it)."""
    limits: tuple[Limit, ...] = ()
    """Hidden true limits the person cannot pass."""
    reaction_mean_s: float = cal.REACTION_MEAN_S
    """Mean time [s] from a request on the screen to the first motion (reading included)."""
    reaction_sd_s: float = cal.REACTION_SD_S
    """Standard deviation [s] of that time."""
    walking_mps: float = cal.WALKING_MPS
    """Mean speed [m/s] of a repositioning step (min-jerk peak is 1.875 times it)."""
    turning_dps: float = cal.TURNING_DPS
    """Mean turning speed [deg/s]."""
    arm_mps: float = cal.ARM_MPS
    """Mean speed [m/s] of an arm part when raising or lowering it."""
    min_move_s: float = cal.MIN_MOVE_S
    """Shortest duration [s] of any voluntary move."""
    accuracy_sd: float = cal.ACCURACY_SD
    """Relative sd of how far the person moves versus the requested amount."""
    compliance: float = 1.0
    """Probability [0, 1] of following a request at all."""
    tremor_m: float = cal.TREMOR_M
    """Sd [m] of slow postural sway (whole body) and of hand tremor."""
    fidget_rate_per_min: float = cal.FIDGET_RATE
    """Mean fidgets per minute while the robot moves."""
    fidget_amplitude_m: float = cal.FIDGET_AMPLITUDE_M
    """Size [m] of one fidget (an arm raise or a body shift), then back."""
    noise_sd_m: float = cal.NOISE_SD_M
    """Tracker noise sd [m] per axis on head, neck, torso, shoulders, hips."""
    limb_noise_sd_m: float = cal.LIMB_NOISE_SD_M
    """Tracker noise sd [m] per axis on elbows and knees."""
    hand_noise_sd_m: float = cal.HAND_NOISE_SD_M
    """Tracker noise sd [m] per axis on hands and feet."""
    dropout_probability: float = cal.DROPOUT_PROBABILITY
    """Probability that an occlusion of head or torso by the robot's arm loses tracking."""
    dropout_mean_s: float = cal.DROPOUT_MEAN_S
    """Mean length [s] of a tracking dropout."""
    dropout_sd_s: float = cal.DROPOUT_SD_S
    """Standard deviation [s] of a dropout's length."""

    def __post_init__(self) -> None:
        """Profiles built in code (``dataclasses.replace``) get the file's range checks too."""
        for key, spec in SCHEMA.items():
            attr = _ATTR.get(key, key)
            if spec.kind is float and hasattr(self, attr):
                v = getattr(self, attr)
                if not (isinstance(v, int | float) and spec.in_range(v)):
                    raise InvalidInputError(
                        f"profile {attr} must be in [{spec.lo:g}, {spec.hi:g}]; got {v!r}"
                    )
        if not all(isinstance(lim, Limit) for lim in self.limits):
            raise InvalidInputError(
                "profile limits must be Limit values (see app.simuser.limits.parse_limit)"
            )

    def limit_strings(self) -> tuple[str, ...]:
        return tuple(str(limit) for limit in self.limits)


# TOML key -> UserProfile attribute, where they differ.
_ATTR = {
    "reaction.mean_s": "reaction_mean_s",
    "reaction.sd_s": "reaction_sd_s",
    "speed.walking_mps": "walking_mps",
    "speed.turning_dps": "turning_dps",
    "speed.arm_mps": "arm_mps",
    "speed.min_move_s": "min_move_s",
    "fidget.rate_per_min": "fidget_rate_per_min",
    "fidget.amplitude_m": "fidget_amplitude_m",
    "tracking.noise_sd_m": "noise_sd_m",
    "tracking.limb_noise_sd_m": "limb_noise_sd_m",
    "tracking.hand_noise_sd_m": "hand_noise_sd_m",
    "tracking.dropout_probability": "dropout_probability",
    "tracking.dropout_mean_s": "dropout_mean_s",
    "tracking.dropout_sd_s": "dropout_sd_s",
}


def profile_path(name: str) -> Path:
    """``models/users/<name>.toml``."""
    return USERS_DIR / f"{name}.toml"


def available_profiles() -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in USERS_DIR.glob("*.toml")))


def load_profile(path: str | Path) -> UserProfile:
    """Read and validate a profile file; a bare name means ``models/users/<name>.toml``."""
    p = Path(path)
    if p.suffix != ".toml" and not p.exists():
        if str(p) not in available_profiles():
            raise ConfigError(str(p), None, "no such user profile", ", ".join(available_profiles()))
        p = profile_path(str(p))
    flat = _read_flat(p, seen=())
    return _build(str(p), flat)


def _read_flat(path: Path, seen: tuple[Path, ...]) -> dict[str, object]:
    """Dotted key -> value of a file, after its ``extends`` chain; keys checked per file."""
    f = str(path)
    if path.resolve() in seen:
        raise ConfigError(f, "extends", "profiles extend each other in a cycle")
    raw = read_toml(path, "user profile", ", ".join(available_profiles()))
    base: dict[str, object] = {}
    parent = raw.pop("extends", None)
    if parent is not None:
        if not isinstance(parent, str):
            raise ConfigError(f, "extends", "must be a file name", 'e.g. "tall.toml"')
        base = _read_flat(path.parent / parent, (*seen, path.resolve()))
    base.update(_flatten(f, raw))
    return base


def _flatten(f: str, raw: dict[str, Any]) -> dict[str, object]:
    out: dict[str, object] = {}
    for key, value in raw.items():
        if key in _TABLES:
            if not isinstance(value, dict):
                raise ConfigError(f, key, "must be a table", _valid_keys(key))
            for sub, v in value.items():
                dotted = f"{key}.{sub}"
                if dotted not in SCHEMA:
                    raise ConfigError(f, dotted, "unknown field", _valid_keys(key))
                out[dotted] = v
        elif key in SCHEMA:
            out[key] = value
        else:
            raise ConfigError(f, key, "unknown field", _valid_keys(None))
    return out


def _valid_keys(table: str | None) -> str:
    if table is None:
        return ", ".join(["extends", *sorted({k.split(".")[0] for k in SCHEMA})])
    return ", ".join(k for k in SCHEMA if k.startswith(table + "."))


def _build(f: str, flat: dict[str, object]) -> UserProfile:
    # each value of the kind its SCHEMA field says (checked by _check): Any from here on
    values: dict[str, Any] = {
        key: _check(f, key, flat.get(key, spec.default)) for key, spec in SCHEMA.items()
    }
    limits = _check_limits(f, values["limits"])
    start = Placement(values["start.x"], values["start.y"], math.radians(values["start.yaw_deg"]))
    kwargs = {_ATTR[k]: v for k, v in values.items() if k in _ATTR}
    kwargs.update(
        {k: values[k] for k in ("name", "height_m", "seated", "compliance", "tremor_m", "accuracy_sd")}
    )
    return UserProfile(start=start, limits=limits, **kwargs)


def _check(f: str, key: str, value: object) -> object:
    spec = SCHEMA[key]
    if value is None:
        raise ConfigError(f, key, "is required", spec.doc)
    if spec.kind is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f, key, f"must be a number, got {value!r}", spec.doc)
        v = float(value)
        if not spec.in_range(v):
            raise ConfigError(f, key, f"out of range: {value!r}", f"{spec.lo:g} to {spec.hi:g} {spec.doc}")
        return v
    if not isinstance(value, spec.kind):
        raise ConfigError(f, key, f"must be a {spec.kind.__name__}, got {value!r}", spec.doc)
    return value


def _check_limits(f: str, items: list[Any]) -> tuple[Limit, ...]:
    out = []
    for i, text in enumerate(items):
        try:
            out.append(parse_limit(text))
        except InvalidInputError as e:
            raise ConfigError(f, f"limits[{i}]", str(e), LIMIT_SYNTAX) from None
    _check_consistent(f, out)
    return tuple(out)


def _check_consistent(f: str, limits: list[Limit]) -> None:
    """No part's axis may be both above a bound and below a smaller one: no one could stand anywhere."""
    for a in limits:
        for b in limits:
            if a.part == b.part and a.axis == b.axis and a.op == ">" and b.op == "<" and a.bound > b.bound:
                where = f"{a.part}.{a.axis}"
                raise ConfigError(
                    f,
                    "limits",
                    f"'{a}' and '{b}' contradict each other: no {where} satisfies both",
                    f"'{where} > lo' with '{where} < hi' only when lo <= hi",
                )
