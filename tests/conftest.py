"""Fixtures shared by the test modules."""

from __future__ import annotations

import functools
import os

import pytest

from app.bench import chromium as _chromium
from app.bench.chromium import CHROMIUM, end_group, free_port  # noqa: F401 - for the test modules
from app.paths import PROJECT_ROOT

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
    if getattr(wait, "polls_every_ms", None) is not None:
        return

    @functools.wraps(wait)
    def wait_for_function(self, expression, *, arg=None, timeout=None, polling=ms):
        return wait(self, expression, arg=arg, timeout=timeout, polling=polling)

    wait_for_function.polls_every_ms = ms  # type: ignore[attr-defined]
    Page.wait_for_function = wait_for_function  # type: ignore[method-assign]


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
