"""Baxter's screen prompt image: readable, wrapped, never crashing on odd text."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import InvalidInputError
from app.ui.scene.screen import SCREEN_HEIGHT, SCREEN_WIDTH, render_prompt, to_ascii, wrap_text


def _text_mask(img: np.ndarray) -> np.ndarray:
    return img.max(axis=2) > 128  # white text on black


def _text_rows(mask: np.ndarray) -> int:
    """Number of separate horizontal bands that contain text (i.e. lines drawn)."""
    rows = mask.any(axis=1).astype(int)
    return int(np.sum(np.diff(np.concatenate([[0], rows])) == 1))


def test_prompt_is_a_screen_sized_rgb_image_with_text_in_the_middle():
    img = render_prompt("Please move 0.3 m towards me")
    assert img.shape == (SCREEN_HEIGHT, SCREEN_WIDTH, 3) and img.dtype == np.uint8
    mask = _text_mask(img)
    assert mask[200:400, 100:924].mean() > 0.05  # plenty of ink where the text is
    assert not mask[:20].any() and not mask[-20:].any()  # margins stay clear


def test_short_text_is_large():
    img = render_prompt("Stop")
    ys = np.nonzero(_text_mask(img).any(axis=1))[0]
    assert ys.max() - ys.min() > 60  # glyphs taller than 60 px: readable from a few metres


def test_long_text_wraps_onto_several_lines_inside_the_screen():
    text = "Please turn 30 degrees to your left, then stay still so that I can put the hat on your head."
    img = render_prompt(text)
    mask = _text_mask(img)
    assert _text_rows(mask) >= 3
    cols = np.nonzero(mask.any(axis=0))[0]
    assert cols.min() >= 0.05 * SCREEN_WIDTH and cols.max() <= 0.95 * SCREEN_WIDTH


def test_wrap_keeps_every_word_and_explicit_newlines():
    text = "one two three four five six seven eight nine ten"
    lines = wrap_text(text, 2.0, 400)
    assert len(lines) > 1 and " ".join(lines).split() == text.split()
    assert wrap_text("first\nsecond", 1.0, 900) == ["first", "second"]


def test_empty_text_gives_a_blank_screen():
    img = render_prompt("")
    assert not _text_mask(img).any()
    assert not _text_mask(render_prompt("   \n  ")).any()


def test_very_long_text_is_cut_with_an_ellipsis_and_stays_inside():
    img = render_prompt("word " * 3000)
    mask = _text_mask(img)
    assert mask.any()
    assert not mask[:10].any() and not mask[-10:].any()
    lines = wrap_text("x" * 500, 1.0, 800)  # one unbreakable word is broken into line-wide pieces
    assert len(lines) > 1 and "".join(lines) == "x" * 500


def test_unicode_is_transliterated_not_crashing():
    assert to_ascii("Drehen Sie sich um 30° — bitte") == "Drehen Sie sich um 30 deg - bitte"
    assert to_ascii("café") == "cafe"
    assert to_ascii("日本") == "??"
    img = render_prompt("Ünïcødé ✓ 日本語 \t\x00")
    assert _text_mask(img).any()


def test_other_sizes_and_colours():
    img = render_prompt("Hello", 512, 300, background=(255, 255, 255), foreground=(0, 0, 0))
    assert img.shape == (300, 512, 3)
    assert (img.min(axis=2) < 100).any() and img[0, 0].tolist() == [255, 255, 255]


@pytest.mark.parametrize("size", [(0, 600), (1024, 10), (1024.5, 600), (True, 600)])
def test_bad_sizes_are_refused(size):
    with pytest.raises(InvalidInputError, match="prompt image"):
        render_prompt("x", *size)


def test_non_text_is_refused():
    with pytest.raises(InvalidInputError, match="string"):
        render_prompt(None)  # type: ignore[arg-type]
