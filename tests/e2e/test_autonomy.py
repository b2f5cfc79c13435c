"""Start an autonomous run from the browser and abort it: the robot holds within one tick of the abort
arriving server-side (no tick started after it runs before the hold), read from the loop's own tick log."""

from __future__ import annotations

import subprocess
import sys

import pytest

from console.config import ConsoleConfig
from console.control.outcome import EndReason
from console.control.safety import SafetyConfig
from console.perception.evaluation import interior_point
from console.perception.oracle import oracle_masks
from console.perception.prompts import PromptSet
from tests.e2e.conftest import wait_for

pytestmark = pytest.mark.e2e


@pytest.fixture(scope="session")
def tiny_checkpoint(tmp_path_factory):
    """A real (tiny) checkpoint trained on two short scripted-expert demos, through the CLI users run."""
    root = tmp_path_factory.mktemp("policy")
    cli = [sys.executable, "-m", "console.cli"]
    subprocess.run([*cli, "demos", "--count", "2", "--ticks", "30", "--image-size", "64", "--out", str(root / "demos")],
                   check=True, capture_output=True, timeout=300)
    ckpt = root / "tiny.pt"
    subprocess.run([*cli, "train", "--demos", str(root / "demos"), "--out", str(ckpt), "--preset", "tiny"],
                   check=True, capture_output=True, timeout=300)
    return ckpt


def test_start_then_abort_holds_within_one_tick(console_factory, open_page, tiny_checkpoint):
    # A 3-epoch model wanders, and a software-rendering browser on 2 cores starves the sim camera and the
    # loop: a wide workspace and lenient camera and overrun watchdogs keep the supervisor from ending the
    # run before the abort (a target the wandering model pushes ahead of the starved sim joints included),
    # and no perception rate is required to start it, as in console_factory
    # (the rules have their own tests in tests/integration/test_safety_rules.py and test_slow_perception.py).
    config = ConsoleConfig(safety=SafetyConfig(workspace_min=(-1.0, -1.0, 0.0), workspace_max=(2.0, 1.0, 2.0),
                                               stale_perception_ms=2000.0, overrun_ticks=10.0, max_target_jump_rad=1.5,
                                               min_perception_hz=0.0))
    app = console_factory(policy=str(tiny_checkpoint), config=config)
    page = open_page(app)
    wait_for(lambda: app.loop.bus.latest().perception.rgb is not None, timeout=90)  # the sim camera's first frame: its own process starts first (slow on a busy machine)
    truth = oracle_masks(app.robot.read().truth.object_ids)
    prompts = PromptSet(app.ui.image_size)
    for k, obj in enumerate(("sock", "foot")):
        prompts = prompts.add(obj, *interior_point(truth[k]))
    assert app.set_prompts(None, None, prompts)

    page.get_by_role("tab", name="Run").click()
    page.get_by_role("button", name="Start autonomous dressing").click()
    wait_for(lambda: app.loop.bus.latest().autonomy.tick >= 10, timeout=30,
             message=lambda: f"mode {app.loop.bus.latest().mode}, {app.loop.bus.latest().message}")
    assert app.loop.bus.latest().mode.value == "AUTONOMOUS", app.loop.bus.latest().message

    page.get_by_role("button", name="Abort").click()
    stop = wait_for(lambda: next((r for r in reversed(app.loop.tick_log) if r.event == "Stop"), None))
    # Within one tick, counted in the loop's ticks, not in seconds (a starved 2-core machine can delay
    # the whole loop; `dressing-console bench loop` measures the latency): no tick that started after
    # the abort arrived ran before the hold was sent.
    log = list(app.loop.tick_log)
    before_hold = log[:log.index(stop)]
    late = [r.tick for r in before_hold if r.event is None and r.t_start > stop.t_posted]
    assert not late, f"ticks {late} started after the abort arrived and ran before the hold"
    wait_for(lambda: len([r for r in app.loop.tick_log if r.t_start > stop.t_posted]) >= 5)
    after = [r for r in app.loop.tick_log if r.t_start > stop.t_posted and r.event is None]
    assert after and all(r.held for r in after), "a tick after the abort moved the robot"
    snap = app.loop.bus.latest()
    assert snap.mode.value == "HOLD" and snap.autonomy.ended.reason == EndReason.ABORTED
    # The operator then chooses: retreat home is offered.
    page.get_by_role("button", name="Retreat to home").wait_for()
