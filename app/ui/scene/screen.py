"""Baxter's head screen: a prompt rendered as an image (OpenCV, no viser).

The same image goes on the robot model's head display in the 3D scene and
on a screen-only view that a monitor facing the person shows full screen
(DESIGN section 1). Baxter's real screen is 1024 x 600 pixels.

Readability first: white text on black, the largest font size at which the
word-wrapped text fits, centred. OpenCV's Hershey fonts draw ASCII only, so
text is transliterated first ("é" -> "e", "°" -> " deg", curly quotes ->
straight ones); a character with no ASCII form becomes "?".
"""

from __future__ import annotations

import unicodedata
from functools import lru_cache

import cv2
import numpy as np

from app.errors import InvalidInputError

SCREEN_WIDTH, SCREEN_HEIGHT = 1024, 600  # [px] Baxter's head display
FONT = cv2.FONT_HERSHEY_DUPLEX
MAX_SCALE, MIN_SCALE, SCALE_STEP = 3.0, 0.9, 0.1  # OpenCV font scales tried, largest first
MARGIN = 0.06  # fraction of the width kept free on each side
LINE_SPACING = 1.45  # line pitch as a multiple of the glyph height
ELLIPSIS = "..."
RGB = tuple[int, int, int]

_ASCII_FORMS = {
    "\u00b0": " deg",
    "\u2018": "'",
    "\u2019": "'",
    "\u201c": '"',
    "\u201d": '"',
    "\u2013": "-",
    "\u2014": "-",
    "\u2026": "...",
    "\u00a0": " ",
    "\u00d7": "x",
    "\u2192": "->",
    "\u2190": "<-",
    "\u00f8": "o",
    "\u00d8": "O",
    "\u00e6": "ae",
    "\u00c6": "AE",
    "\u00df": "ss",
    "\u0153": "oe",
    "\u0142": "l",
}


def to_ascii(text: str) -> str:
    """What Hershey fonts can draw: accents dropped, known symbols spelled out, others "?"."""
    out = []
    for ch in str(text):
        if ch in _ASCII_FORMS:
            out.append(_ASCII_FORMS[ch])
            continue
        if ch.isascii():
            out.append(ch if ch.isprintable() or ch == "\n" else " ")
            continue
        base = unicodedata.normalize("NFKD", ch).encode("ascii", "ignore").decode()
        out.append(base if base and base.isprintable() else "?")
    return "".join(out)


def _thickness(scale: float) -> int:
    return max(2, round(scale * 2.2))


def _width(text: str, scale: float) -> int:
    return cv2.getTextSize(text, FONT, scale, _thickness(scale))[0][0]


def _break_word(word: str, scale: float, max_w: int) -> list[str]:
    """Split a word wider than a line into line-wide pieces."""
    pieces, cur = [], ""
    for ch in word:
        if cur and _width(cur + ch, scale) > max_w:
            pieces.append(cur)
            cur = ""
        cur += ch
    return [*pieces, cur] if cur else pieces


def wrap_text(text: str, scale: float, max_w: int, max_lines: int | None = None) -> list[str]:
    """Greedy word wrap of ASCII ``text`` to lines at most ``max_w`` px wide; newlines kept.

    With ``max_lines``, stops once more than that many lines are made (the rest cannot fit).
    """
    lines: list[str] = []
    for paragraph in text.split("\n"):
        cur = ""
        for word in paragraph.split():
            if max_lines is not None and len(lines) > max_lines:
                return lines
            pieces = _break_word(word, scale, max_w) if _width(word, scale) > max_w else [word]
            for piece in pieces:
                trial = f"{cur} {piece}" if cur else piece
                if cur and _width(trial, scale) > max_w:
                    lines.append(cur)
                    cur = piece
                else:
                    cur = trial
        lines.append(cur)
    while lines and not lines[-1]:
        lines.pop()
    return lines


def _line_pitch(scale: float) -> int:
    h = cv2.getTextSize("Ag", FONT, scale, _thickness(scale))[0][1]
    return int(round(h * LINE_SPACING))


def _layout(text: str, width: int, height: int) -> tuple[list[str], float]:
    """Lines and font scale: the largest scale whose wrapped lines fit; truncated at the smallest."""
    max_w = int(width * (1 - 2 * MARGIN))
    max_h = int(height * (1 - 2 * MARGIN))
    scale = MAX_SCALE * min(width / SCREEN_WIDTH, height / SCREEN_HEIGHT)
    smallest = MIN_SCALE * min(width / SCREEN_WIDTH, height / SCREEN_HEIGHT)
    step = SCALE_STEP * min(width / SCREEN_WIDTH, height / SCREEN_HEIGHT)
    while True:
        lines = wrap_text(text, scale, max_w, max_h // _line_pitch(scale))
        if len(lines) * _line_pitch(scale) <= max_h or scale - step < smallest:
            break
        scale -= step
    n_fit = max(1, max_h // _line_pitch(scale))
    if len(lines) > n_fit:  # still too long at the smallest size: cut and mark it
        lines = lines[:n_fit]
        last = lines[-1]
        while last and _width(last + ELLIPSIS, scale) > max_w:
            last = last[:-1]
        lines[-1] = last.rstrip() + ELLIPSIS
    return lines, scale


def _check_size(width: int, height: int) -> None:
    for name, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or not 64 <= v <= 8192:
            raise InvalidInputError(f"prompt image {name} must be an integer in [64, 8192] px; got {v!r}")


@lru_cache(maxsize=64)
def _render(text: str, width: int, height: int, background: RGB, foreground: RGB) -> np.ndarray:
    img = np.empty((height, width, 3), np.uint8)
    img[:] = background  # drawn directly in RGB: no BGR conversion needed
    lines, scale = _layout(to_ascii(text), width, height)
    if not lines:
        return img
    pitch, thick = _line_pitch(scale), _thickness(scale)
    glyph_h = cv2.getTextSize("Ag", FONT, scale, thick)[0][1]
    top = (height - pitch * len(lines)) // 2 + (pitch + glyph_h) // 2
    for i, line in enumerate(lines):
        x = (width - _width(line, scale)) // 2
        cv2.putText(img, line, (x, top + i * pitch), FONT, scale, foreground, thick, cv2.LINE_AA)
    img.setflags(write=False)
    return img


def render_prompt(
    text: str,
    width: int = SCREEN_WIDTH,
    height: int = SCREEN_HEIGHT,
    *,
    background: RGB = (0, 0, 0),
    foreground: RGB = (255, 255, 255),
) -> np.ndarray:
    """The prompt as a (height, width, 3) RGB uint8 image (read-only; cached per text).

    Empty text gives a plain background. Text too long for the screen at the
    smallest readable size is cut and ends with "...".
    """
    _check_size(width, height)
    if not isinstance(text, str):
        raise InvalidInputError(f"prompt text must be a string; got {type(text).__name__}")
    colours = tuple(tuple(int(c) for c in col) for col in (background, foreground))
    return _render(text, int(width), int(height), *colours)  # type: ignore[arg-type]
