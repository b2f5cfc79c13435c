"""The one way the UI starts an autonomous run or a study trial, and swaps the policy it runs.

Both the Run panel ("Start autonomous dressing") and the Trials panel ("Start trial") call
``start_run``. Every check comes before anything is written, in this order:

1. the role: only the controller starts anything (an observer's press writes nothing anywhere);
2. the study state (``StudyContext.check_begin``): a participant, a session, no trial running or
   waiting for its outcome, a slot left in the schedule;
3. what the loop would refuse (it says so itself: ``ControlLoop.start_refusal``): E-STOP, a latched
   fault, a run in progress, no policy loaded, a prompt missing, perception slower than the policy
   needs; and a recording in progress (a trial records its own).

Only then is the trial opened in the study log (with the checkpoint the loop runs: its name and
content hash) and the start posted. If the loop refuses the post itself (control moved in between),
the trial is withdrawn: a refused start leaves no row and no file behind.

The Run panel starts a study trial when the schedule's next trial is a policy trial, and a free
run (no trial, nothing logged) when no trial is due or the next one is teleop. The Trials panel always
starts the scheduled trial (teleop trials record with StartRecording).

``use_policy`` posts a new policy and waits until the loop runs it, under the same lock as
``start_run``: a trial never logs the checkpoint that a queued swap is about to replace.
"""

from __future__ import annotations

import threading
import time

import viser

from console.control import intents as I
from console.errors import UserError
from console.robot.state import Phase
from console.trials.study import PolicyIdentity
from console.ui.context import UiContext

AUTONOMOUS_TICKS = 300  # the paper's run length at 20 Hz
POLICY_SWAP_TIMEOUT_S = 2.0  # the loop applies UsePolicy on its next tick (50 ms); generous under load
OBSERVING = "you are observing: request control first"

_policy_lock = threading.Lock()  # one start or policy swap at a time (reads loop.policy, then posts)


def policy_identity(policy) -> PolicyIdentity:
    """The name and content hash of the loop's policy (``load_runner`` sets both; a runner built
    elsewhere, e.g. in a test, has no hash)."""
    return PolicyIdentity(str(policy.name), getattr(policy, "sha256", ""))


def _refuse_autonomous(ctx: UiContext) -> PolicyIdentity:
    """Ask the loop first whether it would start (with the prompts the UI has given, perhaps still
    queued); the policy it would run."""
    policy = ctx.loop.policy
    if why := ctx.loop.start_refusal(ctx.services.current_prompts()):
        raise UserError(f"cannot start: {why}")
    return policy_identity(policy)


def start_run(ctx: UiContext, client: viser.ClientHandle | None, client_id: int | None, *,
              scheduled: bool) -> int | None:
    """Start the scheduled trial (``scheduled``: the Trials panel) or, from the Run panel, an autonomous
    run that is the scheduled trial when a policy trial is due. Returns the trial id (None for a free
    run); a UserError says why nothing started, and then nothing was written."""
    if not ctx.controls(client_id):
        raise UserError(OBSERVING)
    study = ctx.services.study
    with _policy_lock, study.lock:
        due = study.trial_context() is not None
        slot = study.check_begin() if scheduled or due else None  # refuses a running / pending trial
        if slot is not None and slot.method == "teleop" and not scheduled:
            slot = None  # the Run panel runs the policy: a teleop trial is started from the Trials panel
        snap = ctx.latest()
        if slot is not None and snap is not None and snap.recording.active:
            raise UserError("a recording is running: stop it before starting a trial")
        if slot is not None and slot.method == "teleop":
            trial = study.begin_trial(None)
            intent: I.Intent = I.StartRecording(client_id, trial, auto_stop_ticks=0)
        else:
            policy = _refuse_autonomous(ctx)
            trial = study.begin_trial(policy) if slot is not None else None
            intent = I.StartAutonomous(client_id, ticks=AUTONOMOUS_TICKS, trial=trial)
        if trial is not None:
            ctx.loop.post(I.MarkPhase(client_id, int(Phase.APPROACH)))  # live marks start afresh
        posted = ctx.loop.post(intent)
        if not posted.ok:
            if trial is not None:
                study.withdraw_trial(trial.trial_id)
            raise UserError(posted.reason)
    ctx.server.flush()
    return trial.trial_id if trial is not None else None


def use_policy(ctx: UiContext, client_id: int | None, runner) -> None:
    """Make the loop run ``runner`` (loaded by ``services.load_policy``); returns once it does.

    Refused (UserError) for observers, during a run and while a study trial is running: the trial logs
    the checkpoint it started with."""
    if not ctx.controls(client_id):
        raise UserError(OBSERVING)
    with _policy_lock:
        snap = ctx.latest()
        if snap is not None and snap.autonomy.active:
            raise UserError("cannot change the policy during an autonomous run")
        running = ctx.services.study.running
        if running is not None:
            raise UserError(f"trial {running.trial_id} is running with the current checkpoint: finish it first")
        posted = ctx.loop.post(I.UsePolicy(client_id, runner))
        if not posted.ok:
            raise UserError(posted.reason)
        deadline = time.monotonic() + POLICY_SWAP_TIMEOUT_S
        while ctx.loop.policy is not runner:
            if time.monotonic() > deadline:
                raise UserError("the control loop did not take the new policy (see the status strip)")
            time.sleep(0.01)
