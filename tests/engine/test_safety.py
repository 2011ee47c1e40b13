"""The safety monitor: ISO/TS 15066 separation, speed scaled by clearance, protective stops."""

from __future__ import annotations

import numpy as np
import pytest

from app.engine.safety import SafetySettings
from app.engine.simulated_robot import SimulatedBaxter
from app.errors import ConfigError
from app.planning.trajectory import time_arm_path
from app.robot.model import default_baxter


def test_shipped_constants_and_the_separation_formula():
    s = SafetySettings.load()
    assert s.human_speed_mps == 1.6 and s.tracker_latency_s > 0 and s.stopping_time_s > 0
    # a person walking at 1.6 m/s: the arm must be at rest 1.6 T_r + Z away, and more when moving
    assert s.stop_distance(1.6) == pytest.approx(1.6 * s.tracker_latency_s + 0.035)
    a = 1.0
    for d in (0.06, 0.1, 0.3):
        v = s.allowed_speed(d, 0.05, a)
        assert v > 0 and s.separation(v, 0.05, a) == pytest.approx(d)  # S_p(v_r) = clearance
    assert s.allowed_speed(0.04, 0.05, a) == 0.0  # inside S_p(0): stop
    assert s.allowed_speed(0.1, 1.6, a) == 0.0  # a moving person 10 cm away: stop


def test_a_bad_constant_is_a_config_error(tmp_path):
    f = tmp_path / "robot.toml"
    f.write_text("[safety]\nhuman_speed_mps = -1\n")
    with pytest.raises(ConfigError) as e:
        SafetySettings.load(f)
    assert e.value.field == "safety.human_speed_mps"
    f.write_text("[safety]\nhuman_speed = 1.6\n")
    with pytest.raises(ConfigError):
        SafetySettings.load(f)


def test_a_speed_scale_slows_the_arm_on_its_path_and_zero_holds_it():
    baxter = default_baxter()
    arm = baxter.arm("right")
    path = np.stack([arm.home, arm.home + 0.3])
    traj = time_arm_path(arm, path, 0.3)
    full, slow = SimulatedBaxter(baxter), SimulatedBaxter(baxter)
    full.execute("right", traj, 0.0)
    slow.execute("right", traj, 0.0)
    slow.set_speed_scale("right", 0.5, 0.0)
    np.testing.assert_allclose(slow.q("right", 1.0), full.q("right", 0.5), atol=1e-9)  # half as far
    slow.set_speed_scale("right", 0.0, 1.0)  # protective stop: held where it is
    np.testing.assert_allclose(slow.q("right", 5.0), full.q("right", 0.5), atol=1e-9)
    assert slow.is_moving(5.0) and not np.any(slow.qd("right", 5.0))
    slow.set_speed_scale("right", 1.0, 5.0)  # resumed: it goes on to the end
    t_end = 5.0 + traj.duration - 0.5
    np.testing.assert_allclose(slow.q("right", t_end + 0.01), traj.end_q, atol=1e-9)
    held = SimulatedBaxter(baxter)
    held.execute("right", traj, 0.0)
    held.set_speed_scale("right", 0.0, 0.2)
    assert held.halt("right", 1.0) == 1.0 and not held.is_moving(1.0)  # held: at rest at once
