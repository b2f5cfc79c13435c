from console.ui.access import PasscodeGate, passcode_matches


class Clock:
    t = 0.0

    def __call__(self):
        return self.t


def test_constant_time_compare():
    assert passcode_matches("sock-42", "sock-42")
    assert not passcode_matches("sock-4", "sock-42")


def test_wrong_passcodes_lock_out_one_browser_with_doubling():
    clock = Clock()
    gate = PasscodeGate("right", max_attempts=3, lockout_s=5.0, clock=clock)
    assert gate.check(1, "a") == (False, "wrong passcode")
    assert gate.check(1, "b")[0] is False
    ok, why = gate.check(1, "c")
    assert not ok and "locked for 5 s" in why
    assert gate.check(1, "right")[0] is False, "even the right passcode waits out the lockout"
    assert gate.check(2, "right") == (True, None), "another browser is not locked"
    clock.t = 6.0
    ok, why = gate.check(1, "d")
    assert not ok and "locked for 10 s" in why, "the lockout doubles"
    clock.t = 17.0
    assert gate.check(1, "right") == (True, None)


def test_a_burst_of_failures_from_many_tabs_locks_the_server():
    clock = Clock()
    gate = PasscodeGate("right", global_max=5, global_window_s=60.0, clock=clock)
    for client in range(5):
        gate.check(client, "guess")
    ok, why = gate.check(99, "right")
    assert not ok and "on this console" in why
    clock.t = 61.0
    assert gate.check(99, "right")[0] is True
