"""A console with a passcode shows nothing before it is entered; wrong ones are refused and rate-limited."""

from __future__ import annotations

import pytest

from tests.e2e.conftest import wait_for

pytestmark = pytest.mark.e2e

PASSCODE_INPUT = ("xpath=//label[normalize-space()='Passcode']/ancestor::div"
                  "[contains(@class,'mantine-Flex-root')][1]//input")


def test_passcode_gate(console_factory, open_page):
    app = console_factory(passcode="blue-sock-seven")
    page = open_page(app, wait_button="Enter")
    assert page.get_by_role("button", name="STOP").count() == 0, "nothing is shown before the passcode"
    assert app.ui.clients == {} and app.roles.controller is None
    field = page.locator(PASSCODE_INPUT)
    gate = app.ui.gate

    def submit(text: str, failures: int) -> None:
        """Type and press Enter until the server counted the attempt (a loaded browser may drop one)."""
        for _ in range(5):
            field.fill(text)
            page.get_by_role("button", name="Enter").click()
            try:
                wait_for(lambda: gate.failures(page.client_id) >= failures, timeout=5)
                return
            except AssertionError:
                continue
        raise AssertionError(f"the server never counted the attempt {text!r}")

    submit("red-sock", 1)
    page.get_by_text("wrong passcode").first.wait_for()
    submit("green-sock", 2)
    submit("blue-sock", 3)
    page.get_by_text("locked for 5 s").first.wait_for()
    field.fill("blue-sock-seven")
    page.get_by_role("button", name="Enter").click()
    page.get_by_text("too many wrong passcodes").first.wait_for()
    assert app.ui.clients == {}, "the right passcode is refused while locked out"

    real_clock = gate.gate.clock
    gate.gate.clock = lambda: real_clock() + 60.0  # as after the lockout expired (unit tests use a clock)
    field.fill("blue-sock-seven")
    page.get_by_role("button", name="Enter").click()
    page.get_by_role("button", name="STOP", exact=True).wait_for()
    wait_for(lambda: app.roles.controller == page.client_id)
    print(f"\nbefore the passcode the browser sent (dropped): {dict(gate.dropped_types)}")
    assert gate.counts["closed_noisy"] == 0, f"a real browser at the prompt is never cut off: {gate.dropped_types}"
