"""The study log in a real browser: it names the checkpoint the loop runs, and an observer writes nothing.

1. The console starts with checkpoint A (the shipped one); the operator loads checkpoint B in the Run
   panel, starts the scheduled trial from the Trials panel, confirms its outcome and downloads the
   report: the trial's row, its episode file and the report name B (file name and sha256), never A.
2. An observer presses "Start autonomous dressing" in the Run panel while a trial is due and every
   other precondition holds: nothing is written (no trial row, no file) and the study is not running.

Participant, session and prompts are set up server-side (their own browser tests exist); everything
is asserted server-side (study log, files on disk) or on the downloaded report.
"""

from __future__ import annotations

import csv
import hashlib
import io
import zipfile
from dataclasses import replace

import pytest

from console.config import ConsoleConfig
from console.control import intents as I
from console.control.safety import SafetyConfig
from console.data.episodes import open_episode
from console.perception.evaluation import interior_point
from console.perception.oracle import oracle_masks
from console.perception.prompts import PromptSet
from console.trials.store import Participant
from tests.e2e.conftest import wait_for

pytestmark = pytest.mark.e2e

# Lenient limits: the run only has to start and record a few ticks before the test stops it, and a
# software-rendering browser on 2 cores slows perception far below the real minimum rate, so no rate is
# required to start (a loaded CI box measured 0.4 Hz); the rules have their own tests in
# tests/integration/test_safety_rules.py and test_slow_perception.py.
LENIENT = ConsoleConfig(safety=SafetyConfig(workspace_min=(-1.0, -1.0, 0.0), workspace_max=(2.0, 1.0, 2.0),
                                            stale_perception_ms=2000.0, overrun_ticks=20.0,
                                            min_perception_hz=0.0))


def sha256(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def checkpoint_b(models):
    """A second real checkpoint: the shipped one with one weight nudged (other bytes, same behaviour)."""
    from console.policy.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint, save_checkpoint

    a = load_checkpoint(SHIPPED_CHECKPOINT)
    state = dict(a.state_dict)
    name = next(k for k, v in state.items() if v.is_floating_point())
    state[name] = state[name] + 1e-4
    return save_checkpoint(models / "B.pt", replace(a, state_dict=state, path=None))


def enrol_with_a_policy_trial_due(app, pid: str) -> None:
    study = app.study
    study.add_participant(Participant(pid, 24.5, consent=True))
    study.start_session("2026-12-18", "op1")
    study.set_design(("ours",), ("known",), 1)
    assert study.check_begin().method == "ours"


def prompt_both_objects(app) -> None:
    wait_for(lambda: app.loop.bus.latest() is not None and app.loop.bus.latest().perception.rgb is not None,
             timeout=90)  # the sim camera's first frame: its own process starts first
    truth = oracle_masks(app.robot.read().truth.object_ids)
    prompts = PromptSet(app.ui.image_size)
    for k, obj in enumerate(("sock", "foot")):
        prompts = prompts.add(obj, *interior_point(truth[k]))
    assert app.set_prompts(None, None, prompts)


def test_a_trial_logs_the_checkpoint_loaded_in_the_run_panel(console_factory, open_page):
    app = console_factory(policy="shipped", config=LENIENT)
    a = app.loop.policy
    b_path = checkpoint_b(app.data_root / "models")  # before the page opens: the dropdown lists it
    b_hash = sha256(b_path)
    assert a.name == "policy_shipped.pt" and a.sha256 == sha256(a.checkpoint.path) != b_hash
    enrol_with_a_policy_trial_due(app, "P11")
    page = open_page(app)
    panels = wait_for(lambda: getattr(app.ui.clients.get(page.client_id), "panels", None))
    run = panels["Run"]
    prompt_both_objects(app)

    # ---- load B in the Run panel -------------------------------------------------------------------
    page.get_by_role("tab", name="Run").click()
    page.get_by_role("combobox", name="Checkpoint").click()
    page.get_by_role("option", name=str(b_path)).click()
    wait_for(lambda: run.checkpoint.value == str(b_path), message=lambda: run.checkpoint.value)
    page.get_by_role("button", name="Load checkpoint").click()
    wait_for(lambda: app.loop.policy.name == "B.pt", timeout=30, message=lambda: list(app.ui.ctx.log)[-3:])
    assert app.loop.policy.sha256 == b_hash
    page.get_by_text(f"B.pt ({b_hash[:12]})").first.wait_for()

    # ---- run the scheduled trial from the Trials panel, then stop it --------------------------------
    page.get_by_role("tab", name="Trials").click()
    page.get_by_role("button", name="Start autonomous trial").click()
    wait_for(lambda: app.study.running is not None, message=lambda: list(app.ui.ctx.log)[-3:])
    (row,) = app.store.open_trials()
    assert (row.checkpoint, row.checkpoint_sha256) == ("B.pt", b_hash), "the open row names B"
    wait_for(lambda: app.loop.bus.latest().autonomy.tick >= 5 or app.study.pending is not None, timeout=60,
             message=lambda: f"mode {app.loop.bus.latest().mode}, {app.loop.bus.latest().message}")
    app.loop.post(I.Stop(None, "test over"))
    wait_for(lambda: app.study.pending is not None, timeout=30, message=lambda: app.loop.bus.latest().message)
    page.get_by_role("button", name="Confirm outcome").click()
    wait_for(lambda: app.study.pending is None, message=lambda: list(app.ui.ctx.log)[-3:])

    (trial,) = app.store.trials(participant_id="P11")
    assert (trial.method, trial.checkpoint, trial.checkpoint_sha256) == ("ours", "B.pt", b_hash)
    with open_episode(app.data_root / trial.episode_path) as ep:
        logged = ep.meta.outcome["trial"]
    assert (logged["checkpoint"], logged["checkpoint_sha256"]) == ("B.pt", b_hash), "the episode names B too"

    # ---- the report says B --------------------------------------------------------------------------
    with page.expect_download(timeout=60_000) as download:
        page.get_by_role("button", name="Download report").click()
    with zipfile.ZipFile(download.value.path()) as z:
        rows = list(csv.DictReader(io.StringIO(z.read("trials.csv").decode())))
        md = z.read("report.md").decode()
    assert [(r["participant_id"], r["checkpoint"], r["checkpoint_sha256"]) for r in rows] == [("P11", "B.pt", b_hash)]
    assert f"| ours | B.pt | `{b_hash}` |" in md and a.name not in md and a.sha256 not in md


def test_an_observers_start_in_the_run_panel_writes_nothing(console_factory, open_page):
    app = console_factory(policy="shipped", config=LENIENT)
    enrol_with_a_policy_trial_due(app, "P12")
    controller = open_page(app)
    observer = open_page(app)
    assert app.roles.controller == controller.client_id != observer.client_id
    run = wait_for(lambda: getattr(app.ui.clients.get(observer.client_id), "panels", {}).get("Run"))
    prompt_both_objects(app)  # every precondition but the role holds: a controller's press would start
    wait_for(lambda: run.start.disabled, message=lambda: "the observer's Start was never disabled")
    # Hiding widgets is only a courtesy: enable the observer's button (a page whose role changed just
    # after it drew, or a hand-made message) and press it for real.
    run.start.disabled = False
    observer.get_by_role("tab", name="Run").click()
    tick = app.loop.bus.latest().tick
    observer.get_by_role("button", name="Start autonomous dressing").click()
    observer.get_by_text("you are observing").first.wait_for()

    after = app.loop.bus.wait_newer(tick + 4, timeout=10.0)
    assert not after.autonomy.active and after.mode.value != "AUTONOMOUS"
    assert app.store.trials(include_open=True) == [], "a refused start left a trial row"
    assert app.study.running is None and "running" not in (app.study.banner() or "")
    assert not (app.data_root / "trials").exists() or not any((app.data_root / "trials").rglob("*")), \
        "a refused start left a file"
    assert app.study.check_begin().method == "ours", "the controller can still start the trial"
