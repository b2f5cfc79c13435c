"""The policy-worker protocol end to end: a real worker process serving our shipped checkpoint.

The worker runs ``console/baselines/worker.py`` as a plain script (as the LeRobot environment runs it)
with the ``console`` backend, so everything but lerobot itself is exercised here: the hello and its
checks, steps that must equal the in-process runner's bit for bit, and the faults that must hold an
autonomous run (a killed worker, a stalled one, an observation of the wrong shape).
"""

from __future__ import annotations

import os
import signal
import sys
import textwrap

import numpy as np
import pytest

from console.baselines.client import WorkerPolicy, worker_policy
from console.control import intents as I
from console.control.outcome import EndReason, SafetyRule
from console.control.snapshot import Mode
from console.errors import UserError
from console.policy.checkpoint import load_checkpoint, resolve_checkpoint
from console.policy.runner import PolicyFailure, PolicyObservation, PolicyRunner
from tests.integration.conftest import prompt_both, wait_for_camera

GENEROUS_S = 30.0  # a shared 2-core machine: the timeout tests below set their own, shorter ones


def observation(rng, h=48, w=64) -> PolicyObservation:
    return PolicyObservation(
        masked_depth=rng.random((2, h, w), dtype=np.float32), masks=rng.random((2, h, w)) > 0.5,
        rgb=rng.integers(0, 255, (h, w, 3), dtype=np.uint8), q_arm=rng.normal(0, 0.5, 14).astype(np.float32),
        tau_arm=rng.normal(0, 2, 14).astype(np.float32), tactile=rng.random(2, dtype=np.float32) * 3)


@pytest.fixture
def worker():
    workers = []

    def start(*worker_args, step_timeout_s=GENEROUS_S):
        w = WorkerPolicy("console", "shipped", step_timeout_s=step_timeout_s, start_timeout_s=120.0,
                         worker_args=tuple(worker_args))
        workers.append(w)
        return w

    yield start
    for w in workers:
        w.close()
        assert w.proc.poll() is not None, "every worker process is gone at the end"


def test_steps_through_the_worker_equal_the_runner_in_this_process(worker):
    w = worker()
    assert w.name == "policy_shipped.pt" and w.pid != os.getpid()
    assert set(w.observation) == {"masked_depth", "masks", "rgb", "q_arm", "tau_arm", "tactile"}
    local = PolicyRunner(load_checkpoint(resolve_checkpoint("shipped")))
    rng = np.random.default_rng(3)
    observations = [observation(rng) for _ in range(25)]  # past the runner's warm-up blend (tick 14)
    for _run in range(2):  # the LSTM state is carried, and a reset forgets it in both
        w.reset()
        local.reset()
        for k, obs in enumerate(observations):
            got, want = w.step(obs), local.step(obs)
            assert got.tick == want.tick == k
            np.testing.assert_array_equal(got.q_arm_next, want.q_arm_next)
            np.testing.assert_array_equal(got.keypoints_now, want.keypoints_now)
            np.testing.assert_array_equal(got.keypoints_next, want.keypoints_next)
    w.close()
    assert w.proc.wait(5) == 0, "bye ends the worker cleanly"


def test_a_worker_killed_mid_run_holds_the_robot_with_a_fault_naming_it(make_loop, worker):
    w = worker()
    loop = make_loop(policy=w)
    wait_for_camera(loop)
    prompt_both(loop)
    loop.post(I.StartAutonomous(None, ticks=300))
    for _ in range(5):
        snap = loop.step()
    assert snap.mode == Mode.AUTONOMOUS and snap.safety.fault is None
    os.kill(w.pid, signal.SIGKILL)
    w.proc.wait(10)
    snap = loop.step()
    assert snap.mode == Mode.HOLD and loop.tick_log[-1].held
    fault = snap.safety.fault
    assert fault.rule == SafetyRule.POLICY_FAILURE
    assert f"pid {w.pid}" in fault.detail and "killed by signal 9" in fault.detail, fault.detail
    assert snap.autonomy.ended.reason == EndReason.FAULT
    with pytest.raises(PolicyFailure, match=f"pid {w.pid}"):  # it stays failed: no run on a dead worker
        w.step(observation(np.random.default_rng(0)))


def test_a_worker_answering_later_than_allowed_holds_the_run(make_loop, worker):
    # Answers the first 3 steps at once, then takes 6 s per step: past the 2 s allowed here (the
    # console allows one 50 ms tick; a longer limit keeps the fast steps in time on a busy machine).
    w = worker("--test-delay-ms", "6000", "--test-delay-after", "3", step_timeout_s=2.0)
    loop = make_loop(policy=w)
    wait_for_camera(loop)
    prompt_both(loop)
    loop.post(I.StartAutonomous(None, ticks=300))
    modes = [loop.step().mode for _ in range(5)]  # the start's tick runs the first step
    snap = loop.bus.latest()
    assert modes == [Mode.AUTONOMOUS] * 3 + [Mode.HOLD] * 2, modes
    assert snap.safety.fault.rule == SafetyRule.POLICY_FAILURE
    assert "no answer to step within 2000 ms" in snap.safety.fault.detail, snap.safety.fault.detail
    assert w.proc.wait(10) is not None, "a late worker is stopped (its answer would be out of step)"


def test_an_observation_of_the_wrong_shape_is_a_failure_not_a_wrong_action(worker):
    w = worker()
    rng = np.random.default_rng(1)
    good = observation(rng)
    w.step(good)
    bad = PolicyObservation(good.masked_depth, good.masks, good.rgb, good.q_arm[:7], good.tau_arm, good.tactile)
    with pytest.raises(PolicyFailure, match=r"observation q_arm is float32\[7\], the policy reads float32\[14\]"):
        w.step(bad)


def test_a_console_checkpoint_by_name_runs_in_a_worker_with_the_files_hash():
    import hashlib

    policy = worker_policy("console:shipped", step_timeout_s=GENEROUS_S)
    try:
        assert policy.name == "policy_shipped.pt" and policy.proc.poll() is None
        assert policy.sha256 == hashlib.sha256(resolve_checkpoint("shipped").read_bytes()).hexdigest()
        assert policy.step(observation(np.random.default_rng(2))).q_arm_next.shape == (14,)
    finally:
        policy.close()


def test_a_worker_whose_hello_does_not_fit_is_refused_in_one_line(tmp_path):
    """A real process speaking the protocol, declaring a 7-joint action (a policy for another arm)."""
    script = tmp_path / "other_arm_worker.py"
    script.write_text(textwrap.dedent("""
        import sys
        from console.baselines import protocol as P
        msg = P.read_message(0)
        P.write_message(1, P.Message("hello", {"protocol": P.PROTOCOL_VERSION, "policy": "other-arm",
            "observation": {"q_arm": P.spec_of([7], "float32")}, "action": P.spec_of([7], "float32")}))
        P.read_message(0)  # the console's bye, or the end of stdin
    """))
    with pytest.raises(UserError) as err:
        WorkerPolicy("console", "unused", sys.executable, worker_args=(), python_script=script)
    text = str(err.value)
    assert "\n" not in text and "reads q_arm of shape [7], the robot gives [14]" in text, text


def test_a_checkpoint_the_worker_cannot_load_is_refused_in_one_line(tmp_path):
    missing = tmp_path / "no_such.pt"
    with pytest.raises(UserError) as err:
        worker_policy(f"console:{missing}")
    text = str(err.value)
    assert "\n" not in text and f"cannot load console checkpoint {missing}" in text, text
    with pytest.raises(UserError, match="unknown policy worker backend 'tensorflow'"):
        worker_policy("tensorflow:/x")


def test_a_lerobot_policy_needs_a_checkpoint_folder_and_the_environment(tmp_path, monkeypatch):
    with pytest.raises(UserError, match="holds no LeRobot checkpoint"):
        worker_policy(f"lerobot:{tmp_path}")
    folder = tmp_path / "checkpoints" / "last" / "pretrained_model"
    folder.mkdir(parents=True)
    (folder / "config.json").write_text("{}")
    (folder / "model.safetensors").write_bytes(b"")
    monkeypatch.setenv("DRESSING_LEROBOT_ENV", str(tmp_path / "no-env"))
    with pytest.raises(UserError, match="no LeRobot environment at .*no-env: run `make baselines`"):
        worker_policy(f"lerobot:{tmp_path}")


def test_ctrl_c_in_the_terminal_is_the_consoles_to_handle_not_the_workers(worker):
    w = worker()
    os.kill(w.pid, signal.SIGINT)  # what a Ctrl-C sends the whole foreground process group
    assert w.step(observation(np.random.default_rng(4))).q_arm_next.shape == (14,)
    assert w.proc.poll() is None


def test_a_worker_dead_before_the_run_starts_holds_at_its_first_tick(make_loop, worker):
    w = worker()
    loop = make_loop(policy=w)
    wait_for_camera(loop)
    prompt_both(loop)
    os.kill(w.pid, signal.SIGKILL)
    w.proc.wait(10)
    loop.post(I.StartAutonomous(None, ticks=300))  # the mode's enter resets the (dead) worker
    snap = loop.step()
    assert snap.mode == Mode.HOLD and snap.safety.fault.rule == SafetyRule.POLICY_FAILURE
    assert f"pid {w.pid}" in snap.safety.fault.detail and "reset" in snap.safety.fault.detail, snap.safety.fault.detail
    assert "control loop error" not in (snap.message or "")
