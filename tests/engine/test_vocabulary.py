"""The engine's words are defined once: the README's outcome table and storage's filter follow them."""

from __future__ import annotations

from app.engine.episode import _PHASE_STEPS
from app.engine.vocabulary import LINES, MODES, OUTCOME_MEANINGS, OUTCOMES, Phase
from app.paths import PROJECT_ROOT
from app.storage.episode_list import INTERRUPTED, KNOWN_OUTCOMES


def test_every_phase_runs_a_step_and_names_its_line_and_every_outcome_has_a_meaning():
    assert set(_PHASE_STEPS) == set(Phase) - {Phase.DONE}
    assert set(LINES) == set(Phase)
    assert tuple(OUTCOME_MEANINGS) == OUTCOMES
    assert MODES == ("auto", "step", "paused", "aborted")


def test_the_readme_lists_exactly_the_engines_outcomes_with_their_meanings():
    text = (PROJECT_ROOT / "README.md").read_text(encoding="utf-8")
    rows = [line for line in text.splitlines() if line.startswith("| `") and line.count("|") == 3]
    table = {r.split("|")[1].strip(" `"): r.split("|")[2].strip() for r in rows}
    assert {k: table.get(k) for k in OUTCOMES} == OUTCOME_MEANINGS


def test_the_episode_browser_filters_by_every_outcome_and_interrupted():
    assert (*OUTCOMES, INTERRUPTED) == KNOWN_OUTCOMES
