"""The suite's shared set-up: a hypothesis profile without per-example deadlines (a loaded machine
makes an example slower, not wrong; a real hang is bounded by the run), the ``browser`` and
``slow`` markers, and fresh browser pages and studios for the browser tests."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("cadpath", deadline=None, suppress_health_check=[HealthCheck.too_slow], print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "cadpath"))

ROOT = Path(__file__).resolve().parents[1]
#: Test modules that drive the studio in Chromium.
BROWSER_MODULES = {
    "test_studio_browser",
    "test_studio_editor",
    "test_studio_first_day",
    "test_studio_arms",
    "test_studio_program",
}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if item.module is not None and item.module.__name__.rsplit(".", 1)[-1] in BROWSER_MODULES:
            item.add_marker(pytest.mark.browser)


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    """One Chromium for the session; every test gets its own context and page from it."""
    from playwright.sync_api import sync_playwright

    from tests.browser import ARGS, CHROMIUM

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)
        yield b
        b.close()


@pytest.fixture
def studio(tmp_path: Path) -> Iterator[Any]:
    """A studio of its own on a fresh copy of the demo cell."""
    from cadpath.studio.state import StudioState
    from cadpath.studio.studio import Studio

    from tests.browser import free_port

    folder = tmp_path / "demo"
    shutil.copytree(ROOT / "assets" / "demo", folder)
    s = Studio(StudioState.open(folder / "project.json"), host="127.0.0.1", port=free_port())
    yield s
    s.server.stop()


@pytest.fixture
def page(browser: Any, studio: Any) -> Iterator[Any]:
    """A fresh page on this test's studio (its own browser context)."""
    from tests.browser import open_page

    pg = open_page(browser, studio)
    yield pg
    pg.context.close()
