"""User profiles: the shipped people load; bad files name the file, the field and what is valid."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from app.errors import ConfigError, InvalidInputError
from app.simuser.limits import Limit, parse_limit
from app.simuser.profile import available_profiles, load_profile


def test_the_papers_people_are_shipped_with_their_limits():
    names = set(available_profiles())
    assert {"tall", "tall_wheelchair", "tall_wheelchair_left", "short", "short_wheelchair"} <= names
    assert "short_wheelchair_left" in names
    tall, short = load_profile("tall"), load_profile("short")
    assert (tall.height_m, short.height_m) == (1.83, 1.62)
    assert tall.limits == () and not tall.seated
    wc = load_profile("tall_wheelchair")
    assert wc.seated and wc.limit_strings() == ("head.x > 0.9",)
    both = load_profile("short_wheelchair_left")
    assert both.seated and both.height_m == 1.62
    assert both.limit_strings() == ("head.x > 0.9", "head.y > -0.2")


def test_extends_inherits_and_overrides():
    wc = load_profile("tall_wheelchair")
    tall = load_profile("tall")
    assert wc.reaction_mean_s == tall.reaction_mean_s  # inherited
    assert wc.walking_mps < tall.walking_mps  # overridden: wheelchair manoeuvres are slower
    assert wc.start.x == 1.4  # the default start is too far for Baxter (cases B-D)


def test_limits_parse_and_allow():
    lim = parse_limit("head.x > 0.9")
    assert lim == Limit("head", "x", ">", 0.9)
    assert lim.allows(0.95) and lim.allows(0.9) and not lim.allows(0.85)
    assert math.isclose(lim.excess(0.85), 0.05)
    yaw = parse_limit(" torso.yaw<0.35 ")
    assert yaw.allows(0.3) and not yaw.allows(0.4)
    assert str(parse_limit("right_arm.z < 1.4")) == "right_arm.z < 1.4"


@pytest.mark.parametrize(
    "text, says",
    [
        ("head.x >= 0.9", "malformed"),
        ("head x > 0.9", "malformed"),
        ("foot.x > 0.9", "unknown body part 'foot'"),
        ("head.roll > 0.1", "unknown axis 'roll'"),
        ("torso.yaw < 4", "must be in"),
        ("head.x > 12", "must be in"),
    ],
)
def test_bad_limits_say_what_is_valid(text, says):
    with pytest.raises(InvalidInputError, match=says):
        parse_limit(text)


def _write(tmp_path: Path, text: str, name: str = "p.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


GOOD = 'name = "x"\nheight_m = 1.7\n'


@pytest.mark.parametrize(
    "body, field, says",
    [
        (GOOD + "wings = 2\n", "wings", "unknown field"),
        (GOOD + "[speed]\nflying_mps = 2\n", "speed.flying_mps", "unknown field"),
        (GOOD + 'limits = ["foot.x > 0.9"]\n', "limits[0]", "unknown body part"),
        (GOOD + 'limits = ["head.roll > 0.9"]\n', "limits[0]", "unknown axis"),
        (GOOD + 'limits = ["head.x = 0.9"]\n', "limits[0]", "malformed"),
        (GOOD + "compliance = 1.5\n", "compliance", "out of range"),
        (GOOD + "[speed]\nwalking_mps = 0\n", "speed.walking_mps", "out of range"),
        (GOOD + "[reaction]\nmean_s = -1\n", "reaction.mean_s", "out of range"),
        (GOOD + 'seated = "yes"\n', "seated", "must be a bool"),
        (GOOD + 'compliance = "high"\n', "compliance", "must be a number"),
        ('name = "x"\nheight_m = 3.1\n', "height_m", "out of range"),
        ('name = "x"\n', "height_m", "is required"),
        (GOOD + "speed = 3\n", "speed", "must be a table"),
    ],
)
def test_bad_profiles_name_file_field_and_valid_values(tmp_path, body, field, says):
    path = _write(tmp_path, body)
    with pytest.raises(ConfigError) as e:
        load_profile(path)
    err = e.value
    assert err.file == str(path) and err.field == field
    assert says in str(err)
    assert err.valid  # every error says what would be valid
    assert str(path) in str(err) and field in str(err)


def test_unknown_field_lists_the_valid_ones(tmp_path):
    with pytest.raises(ConfigError) as e:
        load_profile(_write(tmp_path, GOOD + "[speed]\nflying_mps = 2\n"))
    assert "speed.walking_mps" in e.value.valid


def test_broken_toml_missing_file_and_cycles(tmp_path):
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_profile(_write(tmp_path, "name = \n"))
    with pytest.raises(ConfigError, match="no such user profile"):
        load_profile("nobody")
    _write(tmp_path, 'extends = "b.toml"\nname = "a"\nheight_m = 1.7\n', "a.toml")
    _write(tmp_path, 'extends = "a.toml"\n', "b.toml")
    with pytest.raises(ConfigError, match="cycle"):
        load_profile(tmp_path / "a.toml")


def test_an_error_in_a_parent_names_the_parent(tmp_path):
    parent = _write(tmp_path, GOOD + "colour = 1\n", "parent.toml")
    child = _write(tmp_path, 'extends = "parent.toml"\n', "child.toml")
    with pytest.raises(ConfigError) as e:
        load_profile(child)
    assert e.value.file == str(parent)


def test_profiles_built_in_code_are_range_checked_too():
    with pytest.raises(InvalidInputError, match=r"compliance must be in \[0, 1\]"):
        dataclasses.replace(load_profile("tall"), compliance=2.0)
    with pytest.raises(InvalidInputError, match="Limit values"):
        dataclasses.replace(load_profile("tall"), limits=("head.x > 0.9",))
