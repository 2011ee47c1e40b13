"""User constraints c = <b, "b.axis op bound", conf> and how they are learned (paper 3.4-3.5).

The rules, exactly as DESIGN section 3 and made precise here:

- **Inferred** (:meth:`ConstraintModel.infer`) when the user stops short of an
  expectation: for each part whose expectation fell short *on the request's
  axis* (more than the expectation's tolerance, in the direction asked), a
  constraint on that part and axis with bound = where the part stopped and the
  op of the action (forwards -> ``b.x >``, backwards ``<``, left ``b.y >``,
  right ``<``, up ``b.z <``, down ``>``, turn left ``b.yaw <``, turn right
  ``>``). Parts that reached the expectation on that axis learn nothing: for
  forwards(x) on the torso every part usually falls short together, which is
  the paper's "for each body part b"; a user who leans their head forwards
  while the torso stays gets only ``torso.x``. This is the default rule,
  ``"shortfall"``; the paper's own, ``"every-part"`` (section 3.5: "a
  constraint c_b is generated for each body part b in B"), infers on the
  request's axis for every part the request moves, where it stopped, short
  or not (:data:`INFERENCE_RULES`).
- **Updated, not duplicated**: if an unlocked constraint with that part, axis
  and op exists, the first one gets bound <- where the part stopped and
  Ns += 1 (the user approached it and did not pass). A stop beyond the old
  bound counts both: Nf += 1 (the old bound failed: ``relax`` at that stop,
  or here if the caller did not relax first) and Ns += 1 (the new one held).
- **Relaxed** (:meth:`ConstraintModel.relax`, at every stop) when the user is
  further than ``margin`` inside the space a constraint forbids: Nf += 1 and
  bound <- the current value, which is never stricter than before. The margin
  keeps tracker noise at a bound from counting as passing it.
- **Locked** (a therapist's): the learner never changes its bound, op or note;
  it still counts Ns (the user stopped at or before it) and Nf (the user was
  found beyond it: once per entry into its forbidden space, see
  ``ConstraintModel.beyond``), so the therapist sees how well it fits. A stop well
  inside a locked bound infers a separate learned constraint.
- **Active** for one pose selection with probability conf (one seeded draw per
  constraint, in order); a locked constraint is always active.
- conf = Ns / (Ns + Nf), or while both are 0 the confidence a therapist gave
  the constraint (``conf0``), else the configurable initial confidence; a newly
  inferred constraint starts at Ns = Nf = 0. The learner bumps
  ``version`` when it changes a bound (storage's optimistic lock); counters
  alone leave it.
"""

from __future__ import annotations

import dataclasses
import re
import uuid
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np

from app.body.parts import AXES, Axis, BodyPartName, BodyState, check_axis, check_part
from app.errors import InvalidInputError, check_name
from app.expectation import fell_short
from app.requests import ACTION_AXIS, ACTION_SIGN, RepositioningRequest

Op = Literal[">", "<"]
OPS: tuple[Op, ...] = get_args(Op)
Source = Literal["learned", "therapist"]
SOURCES: tuple[Source, ...] = get_args(Source)
ChangeKind = Literal["inferred", "updated", "relaxed", "confidence_changed"]
InferenceRule = Literal["shortfall", "every-part"]
INFERENCE_RULES: tuple[InferenceRule, ...] = get_args(InferenceRule)
MARGIN_M = 0.03  # [m] beyond a bound before the user counts as having passed it
MARGIN_RAD = 0.06  # [rad] the same for yaw
_TEXT = re.compile(r"^\s*(\w+)\.(\w+)\s*([<>])\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*$")


def op_of_action(action: str) -> Op:
    """The inequality a stop short of ``action`` infers: moving to - infers >, to + infers <."""
    return ">" if ACTION_SIGN[action] < 0 else "<"


@dataclass(frozen=True)
class Constraint:
    """One limitation of one user: ``part.axis op bound`` with its evidence."""

    part: str
    """Body part b (head, torso, left_arm, right_arm)."""
    axis: str
    """x, y, z [m] or yaw [rad], in world."""
    op: Op
    """">": the value cannot go below bound; "<": it cannot go above."""
    bound: float
    """The value that cannot be passed [m] or [rad]."""
    ns: int = 0
    """Times the user approached it and did not pass."""
    nf: int = 0
    """Times the user passed it."""
    source: Source = "learned"
    """Who made it: the learner or a therapist."""
    locked: bool = False
    """A therapist's lock: always active, bound never changed by the learner."""
    version: int = 1
    """Bumped by every change of bound, op, lock or note (optimistic locking)."""
    note: str = ""
    """Free text (a therapist's reason, "wheelchair")."""
    conf0: float | None = None
    """The confidence a therapist gave it: conf while Ns = Nf = 0 (None: the engine's initial one)."""
    id: int | None = None
    """Database row id, None until stored."""
    uid: str = ""
    """Stable identity across memory and the database (a uuid hex if not given)."""

    def __post_init__(self) -> None:
        check_part(self.part)
        check_axis(self.axis)
        if self.op not in OPS:
            raise InvalidInputError(f"constraint op must be '>' or '<'; got {self.op!r}")
        if self.source not in SOURCES:
            raise InvalidInputError(f"constraint source must be one of {SOURCES}; got {self.source!r}")
        if not np.isfinite(self.bound):
            raise InvalidInputError(f"constraint bound must be finite; got {self.bound!r}")
        if self.conf0 is not None and not 0.0 <= self.conf0 <= 1.0:
            raise InvalidInputError(f"a starting confidence must be in [0, 1]; got {self.conf0!r}")
        if self.ns < 0 or self.nf < 0 or self.version < 1:
            raise InvalidInputError(f"constraint counters must be >= 0 and version >= 1; got {self!r}")
        object.__setattr__(self, "bound", float(self.bound))
        if not self.uid:
            object.__setattr__(self, "uid", uuid.uuid4().hex)

    def confidence(self, initial: float = 1.0) -> float:
        """conf = Ns / (Ns + Nf) in [0, 1]; while there is no evidence yet the therapist's
        starting confidence ``conf0``, or ``initial`` for a learned one."""
        n = self.ns + self.nf
        if n == 0:
            return float(min(1.0, max(0.0, initial if self.conf0 is None else self.conf0)))
        return self.ns / n

    def slack(self, value: float | np.ndarray) -> float | np.ndarray:
        """How far ``value`` is inside the allowed side [m] or [rad]; negative when forbidden."""
        d = np.asarray(value, dtype=float) - self.bound  # yaw: both in (-pi, pi], not wrapped
        s = d if self.op == ">" else -d
        return float(s) if np.ndim(s) == 0 else s

    def allows(self, value: float) -> bool:
        """``value`` satisfies the inequality; the bound itself is allowed (the user stopped there)."""
        return bool(self.slack(value) >= 0.0)

    def allows_many(self, values: np.ndarray) -> np.ndarray:
        """(N,) bool: ``allows`` for an array of values."""
        return np.asarray(self.slack(np.asarray(values, dtype=float))) >= 0.0

    @property
    def key(self) -> tuple[str, str, str]:
        return (self.part, self.axis, self.op)

    @property
    def text(self) -> str:
        """The paper's notation: ``head.x > 0.900``."""
        return f"{self.part}.{self.axis} {self.op} {self.bound:.3f}"

    def replace(self, **changes: Any) -> Constraint:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (events, audit records)."""
        return dataclasses.asdict(self)

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> Constraint:
        names = {f.name for f in dataclasses.fields(Constraint)}
        return Constraint(**{k: v for k, v in d.items() if k in names})

    @staticmethod
    def parse(text: str, **fields: Any) -> Constraint:
        """``Constraint.parse("head.x > 0.9", source="therapist", locked=True)``."""
        m = _TEXT.match(text)
        if not m:
            raise InvalidInputError(
                f"cannot read constraint {text!r}: write 'part.axis > bound' or 'part.axis < bound', "
                f"e.g. 'head.x > 0.9' (axes: {', '.join(AXES)}; yaw in radians)"
            )
        part, axis, op, bound = m.groups()
        return Constraint(
            check_part(part), check_axis(axis), check_name("operator", op, OPS), float(bound), **fields
        )


@dataclass(frozen=True)
class ConstraintChange:
    """What the learner did to one constraint, and why."""

    kind: ChangeKind
    """"inferred", "updated" (bound moved, Ns + 1), "relaxed" (bound loosened, Nf + 1)
    or "confidence_changed" (counters only)."""
    before: Constraint | None
    """The constraint before the change (None when inferred)."""
    after: Constraint
    reason: str
    """Why, in words ("stopped short of forwards(0.30): head at x = 0.912")."""

    @property
    def text(self) -> str:
        return self.after.text

    @property
    def before_dict(self) -> dict[str, Any] | None:
        return None if self.before is None else self.before.to_dict()

    @property
    def after_dict(self) -> dict[str, Any]:
        return self.after.to_dict()

    def to_payload(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "before": self.before_dict,
            "after": self.after_dict,
            "reason": self.reason,
        }


Update = tuple["ConstraintModel", list[ConstraintChange]]


@dataclass(frozen=True)
class ConstraintModel:
    """One user's constraints; learning returns a new model and the changes it made."""

    constraints: tuple[Constraint, ...] = ()
    beyond: frozenset[str] = frozenset()
    """uids of locked constraints the user was beyond at the last stop: a locked bound
    is not relaxed, so Nf counts entering its forbidden space, not every stop there."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "constraints", tuple(self.constraints))
        object.__setattr__(self, "beyond", frozenset(self.beyond))

    def __iter__(self) -> Iterator[Constraint]:
        return iter(self.constraints)

    def __len__(self) -> int:
        return len(self.constraints)

    def find(self, part: str, axis: str, op: str | None = None) -> list[Constraint]:
        return [c for c in self.constraints if c.part == part and c.axis == axis and op in (None, c.op)]

    def by_uid(self, uid: str) -> Constraint | None:
        return next((c for c in self.constraints if c.uid == uid), None)

    def with_constraint(self, c: Constraint) -> ConstraintModel:
        """This model with ``c`` replacing the constraint of the same uid, or appended."""
        cs = list(self.constraints)
        for i, old in enumerate(cs):
            if old.uid == c.uid:
                cs[i] = c
                return ConstraintModel(tuple(cs), self.beyond)
        return ConstraintModel((*cs, c), self.beyond)

    def active(self, rng: np.random.Generator, initial_confidence: float = 1.0) -> list[Constraint]:
        """The constraints in force for one pose selection: each with probability conf, locked always."""
        draws = rng.random(len(self.constraints))  # one draw each, so the stream does not depend on locks
        return [
            c
            for c, u in zip(self.constraints, draws, strict=True)
            if c.locked or u < c.confidence(initial_confidence)
        ]

    def satisfied_by(self, body: BodyState, constraints: list[Constraint] | None = None) -> bool:
        cs = self.constraints if constraints is None else constraints
        return all(c.allows(body.value(c.part, c.axis)) for c in cs)

    # ------------------------------------------------------------------ learning
    def relax(self, body: BodyState, margin_m: float = MARGIN_M, margin_rad: float = MARGIN_RAD) -> Update:
        """At a stop: every constraint the user is beyond (by more than the margin) failed."""
        model, changes, beyond = self, [], set(self.beyond)
        for c in self.constraints:
            v = body.value(c.part, c.axis)
            passed = -c.slack(v)
            if passed <= 0.0:
                beyond.discard(c.uid)  # back on the allowed side
            if passed <= _margin(c.axis, margin_m, margin_rad) or c.uid in beyond:
                continue
            how = f"{c.part}.{c.axis} = {v:.3f} is {passed:.3f} beyond the bound"
            if c.locked:
                beyond.add(c.uid)
                new = c.replace(nf=c.nf + 1)
                ch = ConstraintChange(
                    "confidence_changed", c, new, f"{how}; locked by a therapist: bound kept"
                )
            else:
                new = c.replace(nf=c.nf + 1, bound=v, version=c.version + 1)
                ch = ConstraintChange("relaxed", c, new, f"{how}: relaxed to where the user is")
            model = model.with_constraint(new)
            changes.append(ch)
        return ConstraintModel(model.constraints, frozenset(beyond)), changes

    def infer(
        self,
        request: RepositioningRequest,
        result: Any = None,
        body: BodyState | None = None,
        margin_m: float = MARGIN_M,
        margin_rad: float = MARGIN_RAD,
        rule: InferenceRule = "shortfall",
        cause: str = "",
    ) -> Update:
        """After the user stopped short of ``request``: learn on the request's axis for each short part.

        ``result`` (the vision's expectation check, optional) only skips parts it
        reports as met; the shortfall on the axis is computed here from the
        expectations and ``body``, where the user stopped. With ``rule =
        "every-part"`` (the paper's) every part of the request learns, met or short. ``cause``:
        the reason's words when not a stop short (default "stopped short of <action>(<amount>)").
        """
        if body is None:
            raise InvalidInputError("infer needs the body state where the user stopped")
        if rule not in INFERENCE_RULES:
            raise InvalidInputError(f"unknown inference rule {rule!r} (valid: {', '.join(INFERENCE_RULES)})")
        axis = ACTION_AXIS[request.action]
        op = op_of_action(request.action)
        margin = _margin(axis, margin_m, margin_rad)
        model, changes = self, []
        for e in request.expectations:
            if rule == "shortfall" and (_met(result, e.part) or not fell_short(request, e, body)):
                continue
            v = body.value(e.part, axis)
            how = cause or f"stopped short of {request.action}({request.amount:.2f})"
            why = f"{how}: {e.part}.{axis} = {v:.3f}"
            model, more = model._stop_short(e.part, axis, op, v, margin, why)
            changes += more
        return model, changes

    def learn(
        self,
        request: RepositioningRequest,
        result: Any,
        body: BodyState,
        margin_m: float = MARGIN_M,
        margin_rad: float = MARGIN_RAD,
    ) -> Update:
        """``relax`` then ``infer``, for callers that do not relax at every stop themselves."""
        model, relaxed = self.relax(body, margin_m, margin_rad)
        model, inferred = model.infer(request, result, body, margin_m, margin_rad)
        return model, relaxed + inferred

    def _stop_short(
        self, part: BodyPartName, axis: Axis, op: Op, v: float, margin: float, why: str
    ) -> Update:
        model, changes, updated = self, [], False
        for c in self.find(part, axis, op):
            passed = -c.slack(v)
            if c.locked:
                if passed <= margin:  # approached (or reached) and did not pass
                    new = c.replace(ns=c.ns + 1)
                    changes.append(ConstraintChange("confidence_changed", c, new, f"{why}; locked: counted"))
                    model = model.with_constraint(new)
                continue
            if updated:
                continue  # only the first unlocked one is the learner's to update
            updated = True
            nf = c.nf + 1 if passed > margin else c.nf
            new = c.replace(bound=v, ns=c.ns + 1, nf=nf, version=c.version + int(v != c.bound))
            kind: ChangeKind = (
                "relaxed" if passed > margin else "updated" if v != c.bound else "confidence_changed"
            )
            changes.append(ConstraintChange(kind, c, new, why))
            model = model.with_constraint(new)
        stricter = all(c.slack(v) > margin for c in self.find(part, axis, op) if c.locked)
        if not updated and stricter:
            new = Constraint(part, axis, op, v)
            changes.append(ConstraintChange("inferred", None, new, why))
            model = model.with_constraint(new)
        return model, changes


def _met(result: Any, part: str) -> bool:
    """Whether the vision's expectation check (if any) reports ``part`` as met."""
    parts = getattr(result, "parts", None) or {}
    return bool(getattr(parts.get(part), "met", False))


def _margin(axis: str, margin_m: float, margin_rad: float) -> float:
    return margin_rad if axis == "yaw" else margin_m
