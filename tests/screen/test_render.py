"""Baxter's screen as an image: letters, icon and step line where a person looks for them."""

from __future__ import annotations

from typing import Any, cast

import numpy as np
import pytest

from app.errors import InvalidInputError
from app.requests import ACTIONS
from app.screen import ScreenState, render_prompt
from app.screen.assets import icons
from app.screen.render import SCREEN_HEIGHT, SCREEN_WIDTH, _font, keep_together, wrap_text

FORWARDS_1_OF_2 = ScreenState(text="Please move 30 cm towards me", action="forwards", step=1, steps=2)
FORWARDS_ALONE = ScreenState(text="Please move 30 cm towards me", action="forwards", step=1, steps=1)


def _lit(img: np.ndarray) -> np.ndarray:
    return img.max(axis=2) > 128


def test_baxters_screen_size_and_read_only():
    img = render_prompt("Please move 30 cm towards me")
    assert img.shape == (SCREEN_HEIGHT, SCREEN_WIDTH, 3) and img.dtype == np.uint8
    assert not img.flags.writeable
    assert _lit(img).any()


def test_empty_text_is_a_black_screen():
    assert not render_prompt("").any()


def test_icon_on_the_left_text_on_the_right():
    icon_only = _lit(render_prompt(ScreenState(text="", action="forwards")))
    with_text = _lit(render_prompt(ScreenState(text="Please move 30 cm towards me", action="forwards")))
    left, right = slice(0, int(0.3 * SCREEN_WIDTH)), slice(int(0.3 * SCREEN_WIDTH), None)
    assert icon_only[:, left].sum() > 20_000 and not icon_only[:, right].any()  # the arrow fills its column
    assert (with_text[:, left] == icon_only[:, left]).all()  # no letter runs into it
    assert with_text[:, right].sum() > 5_000


def test_every_action_has_its_own_icon():
    drawn = {
        a: _lit(render_prompt(ScreenState(text="x", action=a)))[:, : int(0.3 * SCREEN_WIDTH)] for a in ACTIONS
    }
    for a in ACTIONS:
        assert drawn[a].sum() > 2000, a
    pairs = [(a, b) for i, a in enumerate(ACTIONS) for b in ACTIONS[i + 1 :]]
    for a, b in pairs:
        assert (drawn[a] ^ drawn[b]).sum() > 1000, (a, b)  # no two directions look alike
    assert set(icons()) == set(ACTIONS)


def test_step_line_is_yellow_above_the_words():
    img = render_prompt(FORWARDS_1_OF_2)
    yellow = (img[..., 0] > 200) & (img[..., 1] > 170) & (img[..., 2] < 80)
    rows = np.nonzero(yellow.any(axis=1))[0]
    assert rows.size and rows.max() < SCREEN_HEIGHT * 0.3
    single = render_prompt(FORWARDS_ALONE)
    assert not ((single[..., 2] < 80) & (single[..., 0] > 200)).any()  # no step line for one request


def test_long_text_is_cut_with_an_ellipsis_and_stays_inside():
    img = render_prompt("word " * 400)
    lit = _lit(img)
    assert lit.any()
    assert not lit[:5].any() and not lit[-5:].any() and not lit[:, :5].any() and not lit[:, -5:].any()


def test_unicode_is_drawn_not_replaced():
    assert render_prompt("Bitte drehen Sie sich um 20° nach links, é").any()


def test_numbers_keep_their_units():
    assert keep_together("Please move 30 cm towards me") == "Please move 30\u00a0cm towards me"
    lines = wrap_text(keep_together("Please move 30 cm towards me"), _font(120), 420)
    assert any("30\u00a0cm" in line for line in lines)


@pytest.mark.parametrize("bad", [0, 63, 9000, 1.5, True])
def test_bad_sizes_are_refused(bad):
    with pytest.raises(InvalidInputError, match=r"\[64, 8192\]"):
        render_prompt("x", width=bad)


def test_bad_text_type_is_refused():
    with pytest.raises(InvalidInputError, match="string or a ScreenState"):
        render_prompt(cast(Any, 42))
