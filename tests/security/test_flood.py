"""An attacker flooding wrong passcodes never locks the operator out (issue 15), and the loop keeps 20 Hz.

The attacker (127.0.0.2, another process, four threads on fresh connections) guesses as fast as the
server answers; its address is locked out within three guesses, and the lockout doubles. Meanwhile the
operator (127.0.0.1) gets in with the right passcode on the first try, twice (a tab reload is a new
client). The loop's own timer (``loop.timer.stats()``) is read before the flood, during the flood alone, and while
the operator's consoles are built during it: the numbers are printed (tests check behaviour; speed is
reported, not asserted).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from tests.security.conftest import PASSCODE, admit, wait_for
from tests.security.wire import RawClient

ROOT = Path(__file__).resolve().parents[2]
ATTACKER, OPERATOR = "127.0.0.2", "127.0.0.1"
FLOOD_S = 22


def _loop_numbers(app, since: tuple[float, float]) -> dict:
    """The loop's timer over its window, and this process's CPU (the server's: the attacker is another
    process) since ``since`` = (wall, cpu)."""
    s = app.loop.timer.stats()
    wall, cpu = time.monotonic() - since[0], time.process_time() - since[1]
    return {"server_cpu_percent": round(100 * cpu / wall, 1), "loop_rate_hz": round(s.rate_hz, 2), "tick_median_ms": round(s.tick_median_ms, 2),
            "tick_p99_ms": round(s.tick_p99_ms, 2), "period_jitter_ms": round(s.period_jitter_ms, 2),
            "overruns": s.overruns, "ticks": s.ticks}


def test_a_flood_of_wrong_passcodes_never_locks_the_operator_out(console_factory):
    app = console_factory(passcode=PASSCODE)
    gate = app.ui.gate.gate
    wait_for(lambda: app.loop.bus.latest() is not None)
    app.loop.timer.reset_window()
    since = (time.monotonic(), time.process_time())
    time.sleep(5.0)
    quiet = _loop_numbers(app, since)

    # niced: a remote attacker's CPU is not the server's (here both share two cores)
    flood = subprocess.Popen(["nice", "-n", "19", sys.executable, "-m", "tests.security.wire", "flood", str(app.port), ATTACKER,
                              str(FLOOD_S), "4"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        wait_for(lambda: gate.failures(ATTACKER) >= 3 and gate.refused_locked > 0, timeout=30,
                 message=lambda: (gate.wrong, gate.refused_locked))
        app.loop.timer.reset_window()
        flood_start = time.monotonic()
        since, turned_away = (flood_start, time.process_time()), app.ui.access.counts["refused_locked_out"]
        time.sleep(6.0)
        flood_only = _loop_numbers(app, since)
        flood_only["connections_per_s"] = round((app.ui.access.counts["refused_locked_out"] - turned_away) / 6.0, 1)

        # the operator, while the attacker's address is locked out: in on the first try
        app.loop.timer.reset_window()
        t0 = time.monotonic()
        since = (t0, time.process_time())
        operator = admit(app, OPERATOR)
        first_s = time.monotonic() - t0
        assert gate.failures(OPERATOR) == 0 and app.ui.access.is_admitted(operator.client_id)
        wait_for(lambda: app.roles.controller == operator.client_id)
        # the operator's tab reloads: a new client id, in on the first try again
        operator.close()
        t0 = time.monotonic()
        operator = admit(app, OPERATOR)
        reload_s = time.monotonic() - t0
        assert gate.failures(OPERATOR) == 0

        # the right passcode from the attacker's address: its new connections are closed at once
        turned_away = app.ui.access.counts["refused_locked_out"]
        locked = RawClient(app.port, ATTACKER)
        locked.announce()
        locked.closed.wait(10)
        assert locked.closed.is_set() and not locked.of_type("GuiButtonMessage")
        assert app.ui.access.counts["refused_locked_out"] > turned_away
        locked.close()

        remaining = FLOOD_S - 1.0 - (time.monotonic() - flood_start)
        if remaining > 0:
            time.sleep(remaining)
        with_operator = _loop_numbers(app, since)
    finally:
        out, err = flood.communicate(timeout=120)
    result = json.loads(out.strip().splitlines()[-1])
    assert flood.returncode == 0, err[-2000:]
    assert result["connections"] > 100, result

    assert app.ui.clients.keys() == {operator.client_id} or operator.client_id in app.ui.clients
    assert all(app.ui.access.address(cid) == OPERATOR for cid in app.ui.clients)
    numbers = {"flood_tries": result["tries"], "flood_connections": result["connections"],
               "wrong_passcodes_compared": gate.wrong, "refused_while_locked": gate.refused_locked,
               "connections_closed_locked_out": app.ui.access.counts["refused_locked_out"],
               "operator_first_try_s": round(first_s, 2), "operator_reload_s": round(reload_s, 2),
               "quiet": quiet, "flood": flood_only, "flood_and_operator_consoles": with_operator}
    print("\nflood: " + json.dumps(numbers))
    assert gate.wrong <= 12, "locked out: the attacker's guesses are almost never compared"
    operator.close()
