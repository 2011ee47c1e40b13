"""Baxter's screen as an image: the prompt's words, its direction icon and "Step 1 of 2".

Baxter's display is 1024 x 600 px; the same image goes on the robot model's
head in the 3D view. Readability from 2 m first: white bold letters on black,
the largest size at which the word-wrapped text fits, the icon in a column of
its own on the left, the step line in yellow above the words. Letters are
DejaVu Sans Bold from ``static/fonts`` (the page uses the same file), so
accents and symbols ("é", "°") are drawn as they are.
"""

from __future__ import annotations

import re
from functools import lru_cache

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from app.errors import InvalidInputError
from app.screen.assets import FONT_PATH, ICON_BOX, icons
from app.screen.state import ScreenState

SCREEN_WIDTH, SCREEN_HEIGHT = 1024, 600  # [px] Baxter's head display
MARGIN = 0.05  # fraction of the width kept free at each edge
ICON_COLUMN = 0.30  # fraction of the width the icon takes when there is one
MAX_PX, MIN_PX = 120, 26  # [px at 600 px height] letter sizes tried, largest first
STEP_PX = 56  # [px at 600 px height] size of the "Step 1 of 2" line
LINE_SPACING = 1.18
ELLIPSIS = "\u2026"
UNIT_GAP = re.compile(r"(\d) (cm|m|mm|degrees)\b")
BACKGROUND, FOREGROUND, STEP_COLOUR = (0, 0, 0), (255, 255, 255), (255, 212, 0)


@lru_cache(maxsize=32)
def _font(px: int) -> ImageFont.FreeTypeFont:
    return ImageFont.truetype(str(FONT_PATH), px)


def keep_together(text: str) -> str:
    """A number and its unit on one line ("30 cm", "20 degrees"): joined by a no-break space."""
    return UNIT_GAP.sub("\\1\u00a0\\2", text)


def wrap_text(text: str, font: ImageFont.FreeTypeFont, max_w: float) -> list[str]:
    """Greedy word wrap to lines at most ``max_w`` px wide (a word wider than a line is split).

    Words are split at plain spaces only, so a no-break space keeps its two sides together.
    """
    lines: list[str] = []
    for paragraph in text.split("\n"):
        cur = ""
        for word in (w for w in paragraph.split(" ") if w.strip()):
            while font.getlength(word) > max_w and len(word) > 1:  # split an over-long word
                cut = max(1, next(i for i in range(len(word), 0, -1) if font.getlength(word[:i]) <= max_w))
                if cur:
                    lines.append(cur)
                    cur = ""
                lines.append(word[:cut])
                word = word[cut:]
            trial = f"{cur} {word}" if cur else word
            if cur and font.getlength(trial) > max_w:
                lines.append(cur)
                cur = word
            else:
                cur = trial
        lines.append(cur)
    while lines and not lines[-1]:
        lines.pop()
    return lines


def _layout(text: str, max_w: float, max_h: float, scale: float) -> tuple[list[str], ImageFont.FreeTypeFont]:
    """The largest letters whose wrapped lines fit the box; cut with an ellipsis at the smallest."""
    px = int(MAX_PX * scale)
    while True:
        font = _font(px)
        lines = wrap_text(text, font, max_w)
        if len(lines) * px * LINE_SPACING <= max_h or px <= MIN_PX * scale:
            break
        px = max(int(MIN_PX * scale), px - max(1, int(4 * scale)))
    n_fit = max(1, int(max_h // (px * LINE_SPACING)))
    if len(lines) > n_fit:
        lines = lines[:n_fit]
        last = lines[-1]
        while last and font.getlength(last + ELLIPSIS) > max_w:
            last = last[:-1]
        lines[-1] = last.rstrip() + ELLIPSIS
    return lines, font


def _draw_icon(draw: ImageDraw.ImageDraw, action: str, x0: float, y0: float, size: float) -> None:
    k = size / ICON_BOX
    for poly in icons()[action]:
        draw.polygon([(x0 + x * k, y0 + y * k) for x, y in poly], fill=FOREGROUND)


@lru_cache(maxsize=64)
def _render(state: ScreenState, width: int, height: int) -> np.ndarray:
    img = Image.new("RGB", (width, height), BACKGROUND)
    draw = ImageDraw.Draw(img)
    scale = height / SCREEN_HEIGHT
    m = MARGIN * width
    left = m
    if state.action is not None:
        size = min(ICON_COLUMN * width - m, height - 2 * m)
        _draw_icon(draw, state.action, m, (height - size) / 2, size)
        left = ICON_COLUMN * width + m / 2
    top, bottom = m, height - m
    if state.step_words:
        step_font = _font(int(STEP_PX * scale))
        draw.text((left, top), state.step_words, font=step_font, fill=STEP_COLOUR)
        top += STEP_PX * scale * 1.5
    box_w, box_h = width - m - left, bottom - top
    if state.text.strip():
        lines, font = _layout(keep_together(state.text), box_w, box_h, scale)
        pitch = font.size * LINE_SPACING
        y = top + (box_h - pitch * len(lines)) / 2
        for line in lines:
            x = left + (box_w - font.getlength(line)) / 2
            draw.text((x, y), line, font=font, fill=FOREGROUND)
            y += pitch
    out = np.asarray(img, dtype=np.uint8).copy()
    out.setflags(write=False)
    return out


def render_prompt(
    text: str | ScreenState, width: int = SCREEN_WIDTH, height: int = SCREEN_HEIGHT
) -> np.ndarray:
    """The screen as a (height, width, 3) RGB uint8 image (read-only; cached).

    ``text`` is the words alone or a whole :class:`ScreenState` (with its icon
    and step line). Empty text gives a plain black screen; text too long for
    the screen at the smallest readable size is cut and ends with "…".
    """
    for name, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or not 64 <= v <= 8192:
            raise InvalidInputError(f"prompt image {name} must be an integer in [64, 8192] px; got {v!r}")
    if isinstance(text, str):
        state = ScreenState(text=text)
    elif isinstance(text, ScreenState):
        state = text.with_seq(0)  # the counter does not change the picture: share the cache
    else:
        raise InvalidInputError(f"prompt text must be a string or a ScreenState; got {type(text).__name__}")
    return _render(state, int(width), int(height))
