"""What Baxter's screen shows at one moment (a frozen value)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from app.errors import InvalidInputError
from app.requests import ACTIONS, RepositioningRequest, check_action


@dataclass(frozen=True)
class ScreenState:
    """The prompt on Baxter's screen: its words, its direction icon and its place in a sequence."""

    text: str = ""
    """The words, from the person's side ("Please move 30 cm towards me"); empty for a blank screen."""
    action: str | None = None
    """The request's motion action (one of ``app.requests.ACTIONS``), drawn as an arrow or turn icon;
    None for a plain message."""
    part: str = ""
    """The body part the request moves ("torso" moves the whole person); empty for a plain message."""
    amount: float = 0.0
    """The request's distance [m] or angle [rad]; 0 for a plain message."""
    step: int = 0
    """1-based place of this request among the requests planned to reach one placement (0: none)."""
    steps: int = 0
    """How many requests that placement needs ("step 1 of 2" is shown when there are several)."""
    seq: int = 0
    """Counts the prompts shown so far; a page that saw ``seq`` knows whether it is up to date."""

    def __post_init__(self) -> None:
        if not isinstance(self.text, str):
            raise InvalidInputError(f"screen text must be a string; got {type(self.text).__name__}")
        if self.action is not None:
            check_action(self.action)
        for name in ("step", "steps", "seq"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise InvalidInputError(f"screen {name} must be an integer >= 0; got {v!r}")
        if self.step > self.steps:
            raise InvalidInputError(f"screen step {self.step} is past the last step ({self.steps})")

    @classmethod
    def for_request(
        cls, request: RepositioningRequest | None, text: str, step: int = 0, steps: int = 0
    ) -> ScreenState:
        """The screen for ``request`` (None: a plain message such as "Please stay still")."""
        if request is None:
            return cls(text=text)
        return cls(text, request.action, request.part, float(request.amount), step, steps)

    @property
    def step_words(self) -> str:
        """ "Step 1 of 2" when the placement needs several requests, else empty."""
        return f"Step {self.step} of {self.steps}" if self.steps > 1 and self.step > 0 else ""

    def with_seq(self, seq: int) -> ScreenState:
        return replace(self, seq=seq)

    def to_json(self) -> dict[str, Any]:
        return {
            "text": self.text,
            "action": self.action,
            "part": self.part,
            "amount": self.amount,
            "step": self.step,
            "steps": self.steps,
            "step_words": self.step_words,
            "seq": self.seq,
        }


__all__ = ["ACTIONS", "ScreenState"]
