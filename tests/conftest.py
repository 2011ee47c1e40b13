"""Fixtures shared by the test modules."""

from __future__ import annotations

import functools
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from app.bench import chromium as _chromium
from app.bench.chromium import CHROMIUM, end_group
from app.body.person import ArmPose, PersonModel, Placement
from app.paths import PROJECT_ROOT
from tests.support.frames import KINECT2

# One cache of seed tables and feasible sets for the whole run, the tests' own subprocesses
# (``python -m app run``, ``simulate``) included: each is computed once, not once per temp dir.
# The app's default, so that ``make run`` after ``make test`` finds them built (and vice versa).
os.environ.setdefault("DRESSING_CACHE_DIR", str(PROJECT_ROOT / ".cache"))


POLL_MS = 100
"""How often a page re-evaluates a ``wait_for_function`` predicate [ms]. Playwright's default is on
every animation frame (60 a second); the predicates here read ``document.body.innerText`` (a walk
of viser's whole panel), and 60 of those a second take CPU from the page's software GL and from
the app under test on a 2-core machine. A test may still pass ``polling=`` itself."""


def _poll_every(ms: int) -> None:
    """Make ``polling=ms`` the default of Playwright's ``Page.wait_for_function`` (once per process)."""
    try:
        from playwright.sync_api import Page
    except ImportError:
        return
    wait = Page.wait_for_function

    @functools.wraps(wait)
    def wait_for_function(self, expression, *, arg=None, timeout=None, polling=ms):
        return wait(self, expression, arg=arg, timeout=timeout, polling=polling)

    pytest.MonkeyPatch().setattr(Page, "wait_for_function", wait_for_function)  # for the whole run


_poll_every(POLL_MS)


@pytest.fixture(scope="session")
def chromium(tmp_path_factory):
    """The DevTools URL of one Debian Chromium for the whole run, in its own process group.

    Each test attaches with Playwright (``_chromium.connect``) and opens its own context
    (``browser.new_context()``): no cookies or pages are shared between tests, and
    ``browser.close()`` closes that context and detaches, leaving Chromium running.
    """
    if not CHROMIUM.exists():
        pytest.skip(_chromium.MISSING)
    with _chromium.Chromium(tmp_path_factory.mktemp("chromium-profile")) as browser:
        yield browser.cdp_url


@pytest.fixture
def browser_page(chromium):
    """A Playwright page in a fresh context of the shared Chromium, closed after the test."""
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        browser = _chromium.connect(p, chromium)
        context = browser.new_context()
        yield context.new_page()
        context.close()
        browser.close()


@pytest.fixture
def downgrade_db():
    """``alembic downgrade base`` on an engine: every migration's downgrade, newest first."""
    from alembic import command
    from alembic.config import Config

    from app.storage.db import ALEMBIC_INI, MIGRATIONS_DIR, foreign_keys_off

    def downgrade(engine) -> None:
        cfg = Config(str(ALEMBIC_INI))
        cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
        with engine.connect() as conn, foreign_keys_off(conn), conn.begin():
            cfg.attributes["connection"] = conn
            command.downgrade(cfg, "base")

    return downgrade


# --- the simulated world ------------------------------------------------------------------------


@pytest.fixture(scope="session")
def sim_world():
    """One simulated world for the run: Baxter, its planner and coarse feasible sets (``--coarse``)
    in the run's cache dir, where the tests' ``run`` / ``simulate --coarse`` subprocesses find them.
    ``sim_world.params`` is the lattice to hand a ``SessionRunner`` of its own."""
    from tests.support.sim import sim_world

    return sim_world()


@pytest.fixture(scope="session")
def learning_trial(sim_world):
    """A real simulated episode with requests, a learned constraint and an arm motion: the
    wheelchair user with both limits, from out of reach (stops short, learns)."""
    from app.experiments.protocols import FAR_START
    from app.experiments.trial import TrialSpec, run_trial
    from app.simuser.profile import load_profile

    profile = load_profile("tall_wheelchair_left")
    return run_trial(sim_world, TrialSpec("learning", profile, FAR_START, seed=3, policy="paper"))


@pytest.fixture(scope="session")
def store_trial(learning_trial):
    """``store_trial(engine, r=None, user="ann", learn=True) -> episode id``: the trial (the learning
    one by default) stored as ``simulate`` stores it, constraint changes too."""
    from app.session.recorder import Recorder
    from app.simuser.profile import load_profile

    def store(engine, r=None, user: str = "ann", learn: bool = True) -> int:
        store = Recorder(engine, strict=True)
        uid = store.user_for_profile(load_profile("tall_wheelchair_left"), user)
        eid = store.save(uid, r or learning_trial, "paper", "hat", learn=learn)
        assert eid is not None
        return eid

    return store


# --- people: joints, wire frames, body states ---------------------------------------------------


@pytest.fixture(scope="session")
def person_joints():
    """``person_joints(x=2.0, y=0.0, yaw=0.0, height=1.75, **arms)``: the (15, 3) world joints of a
    standing person model."""

    def joints(x: float = 2.0, y: float = 0.0, yaw: float = 0.0, height: float = 1.75, **arms: ArmPose):
        return PersonModel(height).skeleton(Placement(x, y, yaw), **arms)

    return joints


@pytest.fixture(scope="session")
def kinect2_recording():
    """``kinect2_recording(name)``: the path of a real Kinect v2 CSV recording of the shared data;
    the test is skipped when the data folder is absent."""

    def path(name: str) -> Path:
        p = KINECT2 / f"{name}.csv"
        if not p.is_file():
            pytest.skip(f"real recordings not available ({p})")
        return p

    return path


@pytest.fixture(scope="session")
def person_body():
    """``person_body(height=1.7, x=0.65, y=0.0, yaw=0.0, seated=False, t=0.0)``: the BodyState the
    tracker reports for a person model at a placement (the vision module's body-part rule on the
    model's skeleton, so templates and requests are tested against the parts really reported)."""
    from app.skeleton import SkeletonFrame
    from app.vision.body_parts import body_state

    def body(height=1.7, x=0.65, y=0.0, yaw=0.0, seated=False, t=0.0):
        joints = PersonModel(height, seated).skeleton(Placement(x, y, yaw))
        return body_state(SkeletonFrame(t, joints, "world"))

    return body


@pytest.fixture(scope="session")
def moved():
    """``moved(body, dx=0, dy=0, dz=0, parts=None, t=None)``: ``body`` with the given parts (all by
    default) shifted by (dx, dy, dz) [m]."""
    from app.body.parts import BodyPartPose, BodyState
    from app.geometry import Pose

    def shift(body, dx=0.0, dy=0.0, dz=0.0, parts=None, t=None):
        parts = parts or tuple(body.parts)
        new = {}
        for name, bp in body.parts.items():
            d = (dx, dy, dz) if name in parts else (0.0, 0.0, 0.0)
            new[name] = BodyPartPose(name, Pose(bp.position + d, bp.quat))
        return BodyState(t=body.t if t is None else t, parts=new, user_yaw=body.user_yaw)

    return shift


# --- the robot ----------------------------------------------------------------------------------


@pytest.fixture(scope="session")
def person_grid():
    """``person_grid(height=1.75, x=0.75, y=0.0, yaw=0.0)``: the capsule grid (5 cm margin) of a
    standing person, in world."""
    from app.body.capsules import skeleton_grid

    def grid(height: float = 1.75, x: float = 0.75, y: float = 0.0, yaw: float = 0.0):
        return skeleton_grid(PersonModel(height).skeleton(Placement(x, y, yaw)))

    return grid


TIGHT_TOL = np.array([0.01, 0.01, 0.01, 0.02, 0.02, 0.02, 0.02])
"""Position [m] and quaternion tolerances of a goal placed exactly on a configuration."""


@pytest.fixture(scope="session")
def goal_at():
    """``goal_at(q, arm="right", tol=TIGHT_TOL)``: a pose goal the gripper reaches exactly at q."""
    from app.robot.model import default_baxter
    from app.tasks.goals import PoseGoal

    def goal(q, arm: str = "right", tol=TIGHT_TOL):
        return PoseGoal(arm, default_baxter().arm(arm).gripper_pose(q), tol, "test goal")

    return goal


# --- the app in a process of its own -----------------------------------------------------------

URL_LINE = re.compile(r"Dressing assistant: (http://\S+)")


class AppProcess:
    """``python -m app run`` as a subprocess in its own session, its output collected."""

    def __init__(self, *args: str):
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "app", "run", *args],
            cwd=PROJECT_ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # as from a terminal
        )
        self.lines: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line)

    @property
    def output(self) -> str:
        return "".join(self.lines)

    def url(self, timeout_s: float) -> str:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            m = URL_LINE.search(self.output)
            if m:
                return m.group(1)
            assert self.proc.poll() is None, f"the app exited early:\n{self.output}"
            time.sleep(0.1)
        raise AssertionError(f"the app printed no URL in {timeout_s} s:\n{self.output}")

    def interrupt(self, timeout_s: float = 30.0) -> int:
        """Ctrl-C (SIGINT to the whole group, as a terminal sends it); returns the exit code."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
        try:
            return self.proc.wait(timeout=timeout_s)
        finally:
            end_group(self.proc)

    def wait(self, timeout_s: float) -> int:
        try:
            return self.proc.wait(timeout=timeout_s)
        finally:
            end_group(self.proc)

    def assert_clean(self) -> None:
        """Nothing in the app's output that a person at the terminal would take for a failure."""
        for bad in ("Traceback", "leaked", "Error:"):
            assert bad not in self.output, f"{bad!r} in the app's output:\n{self.output}"


@pytest.fixture
def live_app():
    """``live_app(*args) -> AppProcess``: ``python -m app run *args`` started; its process group
    ended after the test if the test left it running."""
    started: list[AppProcess] = []

    def start(*args: str) -> AppProcess:
        started.append(AppProcess(*args))
        return started[-1]

    yield start
    for app in started:
        end_group(app.proc)


@pytest.fixture
def live_args(sim_world, tmp_path) -> list[str]:
    """``run``'s arguments for a test: a fresh database and the coarse feasible sets of the run's
    cache dir (built once by ``sim_world``; the subprocess inherits DRESSING_CACHE_DIR)."""
    return ["--coarse", "--db", f"sqlite:///{tmp_path / 'live.sqlite'}", "--screen-port", "0"]
