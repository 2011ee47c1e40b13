"""A settings section of a TOML file read into a frozen dataclass: bad keys and values are named."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from app.engine.safety import SafetySettings
from app.errors import ConfigError
from app.tomlfile import load_settings


@dataclass(frozen=True)
class Knobs:
    speed_mps: float = 1.0
    retries: int = 2
    enabled: bool = True
    name: str = "a"


def _file(tmp_path, text: str):
    f = tmp_path / "knobs.toml"
    f.write_text(text)
    return f


def test_a_section_fills_its_fields_and_the_rest_keep_their_defaults(tmp_path):
    k = load_settings(Knobs, _file(tmp_path, "[knobs]\nspeed_mps = 2\nname = 'b'\n"), "knobs")
    assert k == Knobs(speed_mps=2.0, name="b") and isinstance(k.speed_mps, float)
    assert load_settings(Knobs, _file(tmp_path, "[other]\nx = 1\n"), "knobs") == Knobs()  # no section


@pytest.mark.parametrize(
    ("text", "field", "says"),
    [
        ("[knobs]\nspeed = 1.0\n", "knobs.speed", "unknown field (valid: enabled, name, retries, speed_mps)"),
        ("[knobs]\nspeed_mps = 'fast'\n", "knobs.speed_mps", "must be a number; got 'fast'"),
        ("[knobs]\nspeed_mps = true\n", "knobs.speed_mps", "must be a number; got True"),
        ("[knobs]\nretries = 1.5\n", "knobs.retries", "must be a whole number; got 1.5"),
        ("[knobs]\nenabled = 1\n", "knobs.enabled", "must be true or false; got 1"),
        ("[knobs]\nname = 3\n", "knobs.name", "must be a string; got 3"),
        ("knobs = 3\n", "knobs", "must be a table [knobs]"),
    ],
)
def test_a_bad_key_or_value_names_the_file_the_key_and_what_is_valid(tmp_path, text, field, says):
    f = _file(tmp_path, text)
    with pytest.raises(ConfigError) as e:
        load_settings(Knobs, f, "knobs")
    assert e.value.file == str(f) and e.value.field == field
    assert says in str(e.value) and str(f) in str(e.value)


def test_a_missing_or_broken_file_is_a_config_error_too(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_settings(Knobs, tmp_path / "none.toml", "knobs")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_settings(Knobs, _file(tmp_path, "[knobs\n"), "knobs")


def test_the_check_refuses_a_value_of_the_right_type_with_its_own_words(tmp_path):
    def positive(key: str, v: float) -> str | None:
        return None if v > 0 else f"must be above 0; got {v!r}"

    with pytest.raises(ConfigError, match=r"knobs.speed_mps'?: must be above 0; got -1"):
        load_settings(Knobs, _file(tmp_path, "[knobs]\nspeed_mps = -1\n"), "knobs", check=positive)


def test_the_safety_settings_come_from_the_robot_config_and_refuse_values_out_of_range(tmp_path):
    assert SafetySettings.load() == SafetySettings.load()  # models/robot/baxter.toml reads
    f = _file(tmp_path, "[safety]\nstopping_time_s = 12\n")
    with pytest.raises(ConfigError, match=r"safety.stopping_time_s.*in \[0, 10\)"):
        SafetySettings.load(f)
