import logging

import pytest

from console.errors import UserError
from console.ui.access import ActionLimiter, PasscodeGate, address_key, passcode_matches, resolve_passcode

RIGHT = "right-passcode-42"


class Clock:
    t = 0.0

    def __call__(self):
        return self.t


def test_constant_time_compare():
    assert passcode_matches("sock-42", "sock-42")
    assert not passcode_matches("sock-4", "sock-42")


def test_wrong_passcodes_lock_out_one_address_with_doubling():
    clock = Clock()
    gate = PasscodeGate(RIGHT, max_attempts=3, lockout_s=5.0, clock=clock)
    assert gate.check("10.0.0.9", "a") == (False, "wrong passcode")
    assert gate.check("10.0.0.9", "b")[0] is False
    ok, why = gate.check("10.0.0.9", "c")
    assert not ok and "locked for 5 s" in why
    assert gate.check("10.0.0.9", RIGHT)[0] is False, "even the right passcode waits out the lockout"
    assert gate.check("10.0.0.7", RIGHT) == (True, None), "another address is not locked"
    clock.t = 6.0
    ok, why = gate.check("10.0.0.9", "d")
    assert not ok and "locked for 10 s" in why, "the lockout doubles"
    clock.t = 17.0
    assert gate.check("10.0.0.9", RIGHT) == (True, None)
    assert gate.failures("10.0.0.9") == 0, "the right passcode clears the address"


def test_a_flood_from_one_address_never_refuses_another():
    clock = Clock()
    gate = PasscodeGate(RIGHT, clock=clock)
    for i in range(1000):
        clock.t = i * 0.1
        gate.check("203.0.113.5", f"guess-{i}")
    assert gate.refused_locked > 900 and gate.wrong < 20, "locked out: most guesses are never compared"
    assert gate.check("198.51.100.1", RIGHT) == (True, None)


def test_a_reload_is_the_same_address():
    """The old gate counted per client id, which a reload renews; the address stays."""
    gate = PasscodeGate(RIGHT, max_attempts=2, clock=Clock())
    gate.check("10.0.0.9", "a")
    gate.check("10.0.0.9", "b")
    assert gate.check("10.0.0.9", RIGHT)[0] is False


def test_each_failure_is_logged_with_address_and_time(caplog):
    gate = PasscodeGate(RIGHT, wall_clock=lambda: 1_700_000_000.0)
    with caplog.at_level(logging.WARNING, logger="console.access"):
        gate.check("192.0.2.44", "nope")
    (record,) = caplog.records
    assert "192.0.2.44" in record.getMessage() and "2023-11-1" in record.getMessage()


def test_ipv6_addresses_count_per_64_and_mapped_ipv4_as_ipv4():
    assert address_key("2001:db8:1:2::5") == address_key("2001:db8:1:2:ffff::9") == "2001:db8:1:2::/64"
    assert address_key("::ffff:192.0.2.1") == "192.0.2.1"
    assert address_key("127.0.0.2") == "127.0.0.2"


def test_the_table_of_addresses_stays_bounded():
    gate = PasscodeGate(RIGHT, max_addresses=100, clock=Clock())
    for i in range(1000):
        gate.check(f"10.1.{i // 256}.{i % 256}", "x")
    assert len(gate._failures) <= 100


def test_passcode_rules():
    with pytest.raises(UserError, match="at least 12 characters"):
        resolve_passcode("blue-sock-7", local=True)
    assert resolve_passcode("blue-sock-seven", local=False) == ("blue-sock-seven", False)
    assert resolve_passcode(None, local=True) == (None, False)
    code, generated = resolve_passcode(None, local=False)
    assert generated and len(code) >= 12
    assert resolve_passcode(None, local=False)[0] != code


def test_action_limiter_runs_one_at_a_time_and_once_per_period():
    clock = Clock()
    limiter = ActionLimiter(20.0, clock=clock)
    with limiter.slot() as wait:
        assert wait == 0.0
        with limiter.slot() as inner:
            assert inner > 0, "busy"
    clock.t = 5.0
    with limiter.slot() as wait:
        assert wait == pytest.approx(15.0)
    clock.t = 21.0
    with limiter.slot() as wait:
        assert wait == 0.0
