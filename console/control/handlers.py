"""One handler per intent, looked up by the intent's type (``HANDLERS``).

Each handler runs on the control thread during the tick's drain step, after the stops. A handler
refuses with ``UserError`` (its one line becomes the console's message) and then changes nothing;
``post`` already refused actuation from anyone but the controller.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from console.control import intents as I
from console.control.modes import Autonomy, Hold, Homing, Teleop
from console.control.modes.autonomy import AutonomyLimits
from console.control.outcome import EndReason, RunEnd
from console.control.snapshot import Mode, TickRecord
from console.errors import UserError
from console.perception.prompts import PromptSet
from console.robot.state import OBJECTS, Phase, RobotState
from console.trials.study import TrialContext

if TYPE_CHECKING:
    from console.control.loop import ControlLoop


def serve_stop(loop: ControlLoop, intent: I.Stop | I.EStop, t_posted: float) -> None:
    """Hold now (not at the next tick); an e-stop also latches and ends the recording."""
    loop.robot.hold()
    now = loop.clock()
    loop.q_target = None  # re-anchored to the measured angles at the next read
    if isinstance(intent, I.EStop):
        loop.estop = True
        loop.switch(Hold(Mode.ESTOP), RunEnd(EndReason.ESTOP))
        loop.message = "E-STOP latched: clear it to move again"
        loop.finish_recording()
    elif not loop.estop:
        loop.hold(f"stopped: {intent.reason}", RunEnd(EndReason.ABORTED, intent.reason))
    loop.tick_log.append(TickRecord(loop.tick, now, now, loop.mode.kind.value, True,
                                    event=type(intent).__name__, t_posted=t_posted))


def motion_refused(loop: ControlLoop) -> str | None:
    """Why the robot may not start moving now (a latch the controller must clear), None when it may."""
    if loop.estop:
        return "E-STOP is latched"
    if loop.fault is not None:
        return f"safety fault: {loop.fault} (acknowledge it first)"
    return None


def _refuse_motion(loop: ControlLoop) -> None:
    if why := motion_refused(loop):
        raise UserError(why)
    if loop.running is not None:
        raise UserError("autonomous run in progress")


def _start_recording(loop: ControlLoop, context: I.DemoContext | TrialContext, source: str,
                     auto_stop_ticks: int) -> None:
    loop.marked_phase = Phase.APPROACH  # marks from the last run must not label this one
    prompts = loop.prompts.to_json() if loop.prompts is not None else {}
    path = loop.recording.start(context, source, prompts, auto_stop_ticks)
    loop.message = f"recording {path.name}"


def _teleop(loop: ControlLoop) -> Teleop:
    """The teleop mode, entered if the robot is not teleoperated yet (only from a non-autonomous mode)."""
    _refuse_motion(loop)
    if not isinstance(loop.mode, Teleop):
        loop.switch(Teleop(loop.teleop, loop.dt, loop.config.jog_timeout_s, loop.clock))
    return loop.mode


def jog(loop: ControlLoop, intent: I.Jog, state: RobotState) -> None:
    _teleop(loop).jog(intent)


def set_hand_targets(loop: ControlLoop, intent: I.SetHandTargets, state: RobotState) -> None:
    _teleop(loop).set_hands(intent, loop.q_target)


def go_to_pose(loop: ControlLoop, intent: I.GoHome | I.Retreat, state: RobotState,
               then: I.StartAutonomous | None = None) -> None:
    _refuse_motion(loop)
    pose = getattr(intent, "pose", "dressing_home")
    c = loop.config
    loop.switch(Homing(loop.teleop, loop.model.pose(pose), pose, c.home_speed_fraction, c.home_tolerance_rad,
                       loop.dt, then=then))


def clear_estop(loop: ControlLoop, intent: I.ClearEStop, state: RobotState) -> None:
    if loop.estop:
        loop.estop = False
        loop.hold("E-STOP cleared")


def clear_fault(loop: ControlLoop, intent: I.ClearFault, state: RobotState) -> None:
    if loop.fault is not None:
        loop.message, loop.fault = f"fault acknowledged: {loop.fault}", None


def set_prompts(loop: ControlLoop, intent: I.SetPrompts, state: RobotState) -> None:
    loop.prompts = intent.prompts
    if loop.perception is not None:
        loop.perception.pipeline.set_prompts(intent.prompts)


def start_recording(loop: ControlLoop, intent: I.StartRecording, state: RobotState) -> None:
    source = "policy" if loop.running is not None else "teleop"
    _start_recording(loop, intent.context, source, intent.auto_stop_ticks)


def stop_recording(loop: ControlLoop, intent: I.StopRecording, state: RobotState) -> None:
    loop.finish_recording(discard=intent.discard)


def start_refusal(loop: ControlLoop, prompts: PromptSet | None) -> str | None:
    """Why an autonomous run may not start now, None when it may. Only reads: the UI asks it too,
    before it writes a trial row (``ControlLoop.start_refusal``)."""
    if why := motion_refused(loop):
        return why
    if loop.running is not None:
        return "an autonomous run is in progress"
    if loop.policy is None:
        return "no policy checkpoint is loaded: load one in the Run panel"
    missing = list(prompts.missing()) if prompts is not None else list(OBJECTS)
    if missing:
        return f"click the {' and the '.join(missing)} on the camera image first"
    need = loop.safety.config.min_perception_hz
    rate = loop.perception.rate_hz() if loop.perception is not None else 0.0
    if rate < need:
        return f"perception runs at {rate:.1f} Hz, the policy needs {need:g} Hz (a faster segmenter or a GPU)"
    return None


def start_autonomous(loop: ControlLoop, intent: I.StartAutonomous, state: RobotState) -> None:
    if why := start_refusal(loop, loop.prompts):
        raise UserError(f"cannot start: {why}")
    if loop.safety.start_pose_error(state.q, loop.home) is not None:
        go_to_pose(loop, I.GoHome(intent.client_id), state, then=intent)
        loop.message = "moving to dressing_home first"
        return
    limits = AutonomyLimits(loop.model.arm_indices, loop.safety.max_step, loop.safety.config.stale_perception_ms / 1e3)
    run = Autonomy(loop.policy, intent.ticks, limits, started_t=state.t, trial=intent.trial)
    loop.switch(run)
    loop.message = "autonomous run started"
    if intent.trial is not None and not loop.recording.active:
        _start_recording(loop, intent.trial, "policy", auto_stop_ticks=0)


def use_policy(loop: ControlLoop, intent: I.UsePolicy, state: RobotState) -> None:
    if loop.running is not None:
        raise UserError("cannot change the policy during an autonomous run")
    loop.policy = intent.runner
    loop.message = f"policy: {getattr(intent.runner, 'name', 'none')}"


def reset_scene(loop: ControlLoop, intent: I.ResetScene, state: RobotState) -> None:
    if loop.mode.kind != Mode.HOLD or loop.recording.active:
        raise UserError("reset the scene only while the robot holds (not teleoperating, recording or running)")
    set_condition = getattr(loop.robot, "set_condition", None)
    if set_condition is None:
        raise UserError("scene control needs the simulated robot")
    if intent.condition is not None:
        set_condition(intent.condition)
    else:
        loop.robot.reset_scene()
    loop.q_target = None  # the sim puts the robot back at dressing_home: re-anchor on the next read
    loop.skip_command = True  # and send nothing until that read, or we would pull it back
    loop.message = "scene reset"


def mark_phase(loop: ControlLoop, intent: I.MarkPhase, state: RobotState) -> None:
    loop.marked_phase = Phase(intent.phase)


Handler = Callable[["ControlLoop", Any, RobotState], None]

HANDLERS: dict[type, Handler] = {
    I.Jog: jog,
    I.SetHandTargets: set_hand_targets,
    I.GoHome: go_to_pose,
    I.Retreat: go_to_pose,
    I.ClearEStop: clear_estop,
    I.ClearFault: clear_fault,
    I.SetPrompts: set_prompts,
    I.StartRecording: start_recording,
    I.StopRecording: stop_recording,
    I.StartAutonomous: start_autonomous,
    I.UsePolicy: use_policy,
    I.ResetScene: reset_scene,
    I.MarkPhase: mark_phase,
}
"""Stop and EStop are not here: the loop serves them the moment they are posted (``ControlLoop.post``)."""
