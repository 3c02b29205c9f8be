"""Fixtures of the browser tests: ``alpc explore`` as a subprocess on a free port, and a headless
Chromium (Debian's ``/usr/bin/chromium``) driven by Playwright.

Where Chromium or Playwright is missing the tests skip with the reason (never pass silently);
``.ci/run`` installs Chromium and sets ``ALPC_REQUIRE_BROWSER=1``, which turns a skip into a
failure, so CI cannot pass without having run them.
"""
from __future__ import annotations

import os

import pytest

from browser_helpers import CHROMIUM_ARGS, Explorer, chromium_path


def _skip(reason: str):
    if os.environ.get("ALPC_REQUIRE_BROWSER") == "1":
        pytest.fail(f"ALPC_REQUIRE_BROWSER=1 but {reason}", pytrace=False)
    pytest.skip(reason)


@pytest.fixture(scope="session")
def chromium():
    path = chromium_path()
    if path is None:
        _skip("Chromium is not installed (apt-get install chromium chromium-driver); the browser tests "
                    "need it")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _skip("playwright is not installed (pip install '.[test]')")
    with sync_playwright() as playwright:
        yield playwright, path


@pytest.fixture(scope="module")
def explorer():
    server = Explorer()
    yield server
    code = server.stop()
    assert code == 130, f"alpc explore ended with {code} on Ctrl-C: {server.process.stderr.read()}"


@pytest.fixture()
def browser_page(chromium, tmp_path):
    """A new headless page with an empty profile; every request it makes is recorded in
    ``page.requests`` and any request off 127.0.0.1 is aborted (the test machine has no network
    anyway; aborting makes the check independent of that)."""
    playwright, path = chromium
    context = playwright.chromium.launch_persistent_context(
        str(tmp_path / "profile"), executable_path=path, args=CHROMIUM_ARGS, headless=True,
        viewport={"width": 1400, "height": 1250})
    page = context.new_page()
    page.requests = []

    def route(r):
        page.requests.append(r.request.url)
        if r.request.url.startswith(("http://127.0.0.1:", "ws://127.0.0.1:", "blob:", "data:")):
            r.continue_()
        else:
            r.abort()

    page.route("**/*", route)
    page.on("websocket", lambda ws: page.requests.append(ws.url))
    yield page
    context.close()




def pytest_terminal_summary(terminalreporter):
    """Say it at the end of every run, not only with ``-rs``: the browser tests did not run."""
    if chromium_path() is None:
        terminalreporter.write_line("tests/browser: the browser tests were SKIPPED: Chromium is not installed "
                                    "(apt-get install chromium chromium-driver)", yellow=True, bold=True)
