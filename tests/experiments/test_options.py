"""``simulate tasks --task NAME``: a subset of the templates, a bad name refused before any trial."""

from __future__ import annotations

import pytest

from app.cli import build_parser, main
from app.errors import UnknownNameError
from app.experiments.options import selected_tasks

VALID = ["backpack", "hat", "jacket_sleeve"]


def test_task_option_is_repeatable_and_takes_comma_lists():
    args = build_parser().parse_args(["simulate", "tasks", "--task", "jacket_sleeve,hat", "--task", "hat"])
    assert selected_tasks(args.task, VALID) == ["hat", "jacket_sleeve"]  # in the templates' order, once each
    assert selected_tasks(None, VALID) == VALID  # no --task: every template


def test_unknown_task_names_the_valid_ones():
    with pytest.raises(UnknownNameError) as e:
        selected_tasks(["hat,backpak"], VALID)
    assert "backpak" in str(e.value) and "backpack, hat, jacket_sleeve" in str(e.value)


def test_cli_exits_2_on_a_bad_task_before_running_anything(capsys):
    assert main(["simulate", "tasks", "--task", "scarf", "--trials", "1"]) == 2
    err = capsys.readouterr().err
    assert "unknown task 'scarf'" in err and "backpack, hat, jacket_sleeve" in err
    assert main(["simulate", "table1", "--task", "backpack"]) == 2  # table1 runs the paper's hat only
    assert "simulate tasks" in capsys.readouterr().err
