"""The episode engine alone, on small fakes of its ports: every outcome, every timeout.

The fakes (tests/engine/conftest.py, through the ``engine_run`` fixture) stand
where the engine's protocols are (``app.engine.ports``): a person who stands at
a placement and is tracked or not, still or fidgeting; a vision that reports
that person; a robot whose arm moves for a trajectory's duration; a planner
that answers what the test says. The templates, the body-part rule, the
constraints, the pose selection and the request planning are the real ones.
Each test drives simulated time and asserts what the person (Baxter's screen)
and the operator (the outcome and its message, the events the console shows)
see.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import pytest

from app.engine import events as ev
from app.engine.episode import EpisodeSettings
from app.engine.ports import RobotFaultReport
from app.engine.vocabulary import HALT_REASONS, OUTCOMES
from app.learning.constraints import ConstraintModel
from app.tasks.loader import load_template

WAIT_STAFF = "Please wait for the staff."
LOST_TEXT = "I cannot see you. Please come back in front of me."


def test_success_puts_the_hat_on_and_thanks_the_person(engine_run):
    r = engine_run()
    r.until_done()
    assert r.episode.outcome == "success" and r.finished.outcome == "success"
    assert r.person.screen[-1] == "All done, thank you!"
    assert [type(e) for e in r.events(ev.ExecutionStarted)] == [ev.ExecutionStarted]
    assert r.events(ev.GoalReached)[0].goal == load_template("hat").goals[0].name
    assert r.finished.requests == 0


def test_a_person_moving_mid_motion_halts_the_arm_which_resumes_on_a_new_plan(engine_run):
    r = engine_run(plan_seconds=5.0)
    r.advance(3.0)
    assert r.robot.is_moving(r.t)
    r.vision.moving = True
    r.advance(0.2)
    (halt,) = r.events(ev.ExecutionHalted)
    assert halt.why == "user_moving" and not r.robot.is_moving(r.t)
    r.vision.moving = False
    r.until_done()
    assert r.events(ev.ExecutionResumed) and r.episode.outcome == "success"


def test_an_empty_feasible_set_ends_before_any_request_with_advice_for_a_therapist(engine_run):
    r = engine_run(placements=())
    r.until_done()
    assert r.episode.outcome == "no_placement" and r.finished.requests == 0
    assert "therapist" in r.events(ev.NoPlacement)[0].advice
    assert r.person.screen[-1] == WAIT_STAFF


def test_limits_that_exclude_every_placement_end_with_no_placement(engine_run):
    from app.learning.constraints import Constraint

    locked = ConstraintModel((Constraint("head", "x", ">", 1.6, source="therapist", locked=True),))
    r = engine_run(answers=("unreachable",), constraints=locked)
    r.until_done()
    assert r.episode.outcome == "no_placement"
    assert r.events(ev.NoPlacement)[0].active_constraints == ("head.x > 1.600",)
    assert not r.events(ev.RequestShown)


def test_no_response_repeats_the_request_then_learns_nothing_and_gives_up_after_the_round_limit(engine_run):
    r = engine_run(answers=("unreachable",), max_rounds=1, response_timeout_s=15.0)
    r.advance(5.0)
    (first,) = r.events(ev.RequestShown)
    assert first.action == "backwards" and r.person.screen[-1] == first.text  # to x = 0.95 m, away
    r.advance(15.0)  # no movement for the response timeout: the same request again
    again = r.events(ev.RequestShown)
    assert len(again) == 2 and again[1].text == first.text and not r.events(ev.ExpectationChecked)
    r.until_done()
    (checked,) = r.events(ev.ExpectationChecked)
    assert not checked.met and not checked.answered and "torso" in checked.shortfall
    assert not r.events(ev.ConstraintChanged)  # no move at all: no limit (app/engine/no_answer.py)
    assert r.episode.outcome == "round_limit" and "1 repositioning rounds" in r.finished.message
    assert r.person.screen[-1] == WAIT_STAFF


def test_a_person_who_never_moves_for_two_rounds_ends_no_response_explained_with_nothing_learned(engine_run):
    r = engine_run(answers=("unreachable",), response_timeout_s=15.0)  # app/engine/no_answer.py
    r.until_done()
    assert r.episode.outcome == "no_response" and r.finished.requests == 4
    assert [c.answered for c in r.events(ev.ExpectationChecked)] == [False, False]
    text = r.events(ev.RequestShown)[0].text
    assert f'did not move at all for "{text}"' in r.finished.message
    assert "nothing was learned" in r.finished.message and not r.episode.constraints.constraints
    assert r.person.screen[-1] == WAIT_STAFF


def test_the_operators_stop_halts_the_arm_and_ends_the_episode(engine_run):
    r = engine_run(plan_seconds=10.0)
    r.advance(3.0)
    r.episode.command("aborted")
    (halt,) = r.events(ev.ExecutionHalted)
    assert halt.why == "operator_stop" and not r.robot.is_moving(r.t)
    assert r.episode.outcome == "aborted" and r.finished.message == "stopped by the operator"
    assert [e.mode for e in r.events(ev.ModeChanged)] == ["aborted"]


def test_a_stop_held_between_ticks_dates_the_halt_the_mode_change_and_the_end_at_the_press(engine_run):
    r = engine_run(plan_seconds=10.0)
    r.advance(3.0)
    t_press = r.t + 0.4 / 30  # the runner's Stop robot held the arm between two ticks
    r.episode.command("aborted", t_press)
    at = t_press - r.episode.t_start
    (halt,) = r.events(ev.ExecutionHalted)
    (mode,) = r.events(ev.ModeChanged)
    screen = r.events(ev.ScreenShown)[-1]  # "Please wait for the staff."
    times = (halt.t, mode.t, screen.t, r.finished.t)
    assert times == pytest.approx((at,) * 4, abs=1e-9), (
        f"press at {at:.4f} s; halt, mode change, screen, end at {[round(x, 4) for x in times]}"
    )
    assert r.finished.duration_s == pytest.approx(at, abs=1e-9)


def test_pause_holds_the_arm_and_auto_goes_on(engine_run):
    r = engine_run(plan_seconds=10.0)
    r.advance(3.0)
    r.episode.command("paused")
    assert r.events(ev.ExecutionHalted)[0].why == "operator_pause"
    r.advance(30.0)
    assert not r.episode.done and not r.robot.is_moving(r.t)
    r.episode.command("auto")
    r.until_done()
    assert r.episode.outcome == "success" and r.events(ev.ExecutionResumed)


def test_a_person_who_never_looks_still_is_explained_to_the_operator_then_the_episode_ends(engine_run):
    r = engine_run(still_message_s=10.0, still_timeout_s=60.0)
    r.person.fidget_m = 0.05  # wider than the 25 mm stillness tolerance, every frame
    r.advance(9.5)
    assert not r.events(ev.StillnessWait)
    r.advance(1.0)
    (wait,) = r.events(ev.StillnessWait)
    assert wait.tolerance_mm == 25.0 and "stillness tolerance" in wait.text
    r.until_done()
    assert r.episode.outcome == "not_still" and r.finished.t == pytest.approx(60.0, abs=0.25)
    assert "has not looked still for 60 s" in r.finished.message
    assert not r.events(ev.ExecutionStarted)


def test_a_lost_person_is_asked_back_after_lost_message_s_and_the_episode_ends_after_lost_timeout_s(
    engine_run,
):
    r = engine_run(lost_message_s=3.0, lost_timeout_s=60.0)
    r.advance(0.5)
    r.person.tracked = False
    r.advance(2.5)
    assert r.events(ev.TrackerLost) and LOST_TEXT not in r.person.screen
    r.advance(1.5)
    assert r.person.screen[-1] == LOST_TEXT
    r.until_done()
    assert r.episode.outcome == "tracker_lost" and "for 60 s" in r.finished.message
    assert r.person.screen[-1] == WAIT_STAFF


def test_the_tracker_lost_mid_motion_halts_the_arm_and_it_goes_on_when_the_person_is_back(engine_run):
    r = engine_run(plan_seconds=10.0)
    r.advance(3.0)
    r.person.tracked = False
    r.advance(1.0)
    assert r.events(ev.ExecutionHalted)[0].why == "tracker_lost" and not r.robot.is_moving(r.t)
    r.person.tracked = True
    r.until_done()
    assert r.events(ev.TrackerBack) and r.episode.outcome == "success"


def test_a_planner_that_keeps_failing_ends_with_planner_error_after_its_retries(engine_run):
    r = engine_run(answers=("error",), planner_retries=1)
    r.until_done()
    assert len(r.planner.requests) == 2 and r.episode.outcome == "planner_error"
    assert r.finished.message == "the planner failed: the fake planner says error"
    assert [e.status for e in r.events(ev.PlanAttempted)] == ["error", "error"]


def test_one_planner_timeout_is_retried_and_the_episode_goes_on(engine_run):
    r = engine_run(answers=("timeout", "ok"), planner_retries=1)
    r.until_done()
    assert r.episode.outcome == "success" and len(r.planner.requests) == 2


def test_the_time_limit_halts_the_moving_arm_and_ends_the_episode(engine_run):
    r = engine_run(plan_seconds=100.0, max_duration_s=20.0)
    r.until_done()
    assert r.events(ev.ExecutionHalted)[0].why == "time_limit"
    assert r.episode.outcome == "time_limit" and r.finished.message == "no success within 20 s"
    assert r.finished.t == pytest.approx(20.0, abs=0.25) and not r.robot.is_moving(r.t)


def test_an_estop_halts_the_arm_at_once_and_ends_the_episode(engine_run):
    r = engine_run(plan_seconds=10.0)
    r.advance(3.0)
    r.robot.report = RobotFaultReport("estop", "the e-stop is pressed")
    r.advance(0.1)
    assert r.events(ev.ExecutionHalted)[0].why == "estop"
    assert (
        r.episode.outcome == "robot_fault"
        and r.finished.message == "the robot stopped: the e-stop is pressed"
    )
    assert r.person.screen[-1] == WAIT_STAFF


def test_a_transient_fault_holds_the_episode_and_it_goes_on_when_the_robot_is_back(engine_run):
    r = engine_run(plan_seconds=10.0, robot_lost_timeout_s=10.0)
    r.advance(3.0)
    r.robot.report = RobotFaultReport("joint_states_quiet", "no joint states for 0.5 s", transient=True)
    r.advance(5.0)
    assert not r.episode.done and r.events(ev.RobotFault)[0].transient
    r.robot.report = None
    r.until_done()
    assert r.events(ev.RobotBack) and r.episode.outcome == "success"


def test_a_transient_fault_that_lasts_robot_lost_timeout_s_ends_the_episode(engine_run):
    r = engine_run(plan_seconds=10.0, robot_lost_timeout_s=10.0)
    r.advance(3.0)
    r.robot.report = RobotFaultReport("joint_states_quiet", "no joint states for 0.5 s", transient=True)
    r.advance(9.5)
    assert not r.episode.done
    r.until_done()
    assert r.episode.outcome == "robot_fault"
    assert r.finished.t == pytest.approx(13.0, abs=0.25)


def test_every_outcome_halt_reason_and_timeout_of_the_engine_has_a_test_here():
    """The vocabulary (app/engine/vocabulary.py) and the settings are the lists: a new outcome,
    halt reason or timeout fails here until a test above asserts it."""
    source = Path(__file__).read_text(encoding="utf-8")
    timeouts = [
        f.name
        for f in fields(EpisodeSettings)
        if f.name.endswith(("_timeout_s", "_message_s", "max_duration_s"))
    ]
    missing = [f"outcome {o}" for o in OUTCOMES if f'outcome == "{o}"' not in source]
    missing += [f"halt {h}" for h in HALT_REASONS if f'why == "{h}"' not in source]
    missing += [f"timeout {t}" for t in timeouts if f"{t}=" not in source]
    assert len(timeouts) >= 6 and not missing, missing
