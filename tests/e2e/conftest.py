"""Real-browser fixtures: one Debian Chromium per session (Playwright), a fresh console per test.

Recipe from notes/e2e.md: llvmpipe WebGL flags, no environment map in test builds, assertions made on the
server side (the loop's snapshots and tick log), never sleeps. Readiness is server-side state too (a known
button shown, the client registered, its console built), never frame smoothness or a wall-clock rate: two
software-rendered pages on a slow 2-core machine do not reach 4 fps. A test that clicks in the 3D canvas
waits for what the click needs in the DOM (``wait_canvas``).
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = os.environ.get("E2E_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
BASE = ["--headless", "--no-sandbox", "--disable-quic", "--no-first-run", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage"]
GL = {"llvmpipe": ["--use-gl=angle", "--use-angle=gl-egl", "--ignore-gpu-blocklist"],
      "swiftshader": ["--disable-gpu"]}
CANVAS_OPAQUE = """() => { const cs=[...document.querySelectorAll('canvas')]; if(!cs.length) return false;
  const c=cs.reduce((a,b)=>a.width*a.height>=b.width*b.height?a:b); const o=getComputedStyle(c).opacity;
  return o===''||o==='1'; }"""
READY_S = 90  # generous: page setup on a loaded 2-core machine is the slow part of every test


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, f"rep_{rep.when}", rep)


@pytest.fixture(scope="session")
def browser():
    if not Path(CHROMIUM).exists():
        if os.environ.get("CI"):
            pytest.fail(f"Chromium not found at {CHROMIUM}: run `make test` (it installs Debian's chromium)")
        pytest.skip("Chromium not installed")
    from playwright.sync_api import sync_playwright

    pw = sync_playwright().start()
    args = BASE + GL[os.environ.get("E2E_GL", "llvmpipe")]
    b = pw.chromium.launch(executable_path=CHROMIUM, args=args, timeout=60_000)
    yield b
    b.close()
    pw.stop()


@pytest.fixture
def open_page(browser, request):
    """Open the console in a fresh browser context and wait until it is really ready."""
    contexts = []

    def open_(app, wait_button: str = "STOP"):
        """Load the console; ready = ``wait_button`` shown, the client registered, its console built.

        Behind a passcode gate nothing is built before the passcode: the test waits for that itself."""
        ctx = browser.new_context(viewport={"width": 1280, "height": 800})
        contexts.append(ctx)
        page = ctx.new_page()
        page.set_default_timeout(20_000)
        page.console_log = []
        page.on("console", lambda m: page.console_log.append(m.text))
        page.on("pageerror", lambda e: page.console_log.append(f"pageerror: {e}"))
        before = set(app.server.get_clients())
        page.goto(f"http://127.0.0.1:{app.port}", timeout=READY_S * 1000)
        page.get_by_role("button", name=wait_button).first.wait_for(state="visible", timeout=READY_S * 1000)
        new = wait_for(lambda: set(app.server.get_clients()) - before, timeout=READY_S,
                       message=lambda: "the server never registered the browser")
        page.client_id = max(new)
        if app.ui.gate is None:
            assert app.ui.wait_console(page.client_id, timeout=READY_S) is not None, \
                f"the console for client {page.client_id} was never built; log: {list(app.ui.ctx.log)[-3:]}"
        return page

    yield open_
    failed = any(getattr(request.node, f"rep_{w}", None) and getattr(request.node, f"rep_{w}").failed
                 for w in ("setup", "call"))
    out = Path(os.environ.get("E2E_ARTIFACTS", "e2e-artifacts"))
    for i, ctx in enumerate(contexts):
        if failed:
            out.mkdir(parents=True, exist_ok=True)
            for j, page in enumerate(ctx.pages):
                try:
                    page.screenshot(path=str(out / f"{request.node.name}-{i}-{j}.png"), timeout=10_000)
                except Exception as err:  # a stalled page must not hide the real failure
                    print(f"screenshot failed: {err}")
                (out / f"{request.node.name}-{i}-{j}.log").write_text("\n".join(getattr(page, "console_log", [])))
        ctx.close()


def wait_canvas(page, timeout_s: float = READY_S) -> None:
    """The 3D canvas has faded in, so clicks and screenshots reach the scene (a DOM state, not a frame rate)."""
    page.wait_for_function(CANVAS_OPAQUE, timeout=timeout_s * 1000, polling=100)


def wait_for(predicate, timeout: float = 10.0, interval: float = 0.02, message=None):
    """Poll a server-side condition (tests assert on the server, never on sleeps)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f"condition not met within {timeout} s" + (f": {message()}" if message else ""))


def target_still(app) -> bool:
    """The commanded target did not change over two ticks (the deadman or a stop took effect)."""
    a = app.loop.bus.latest()
    b = app.loop.bus.wait_newer(a.tick + 2, timeout=10.0)  # returns after two ticks
    return bool(np.abs(b.q_target - a.q_target).max() < 1e-9)
