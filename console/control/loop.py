"""The 20 Hz control loop: the only code that commands the robot.

Each tick: read the robot -> apply queued intents -> perception -> decide a target for the mode
-> safety check -> command (or hold) -> record -> publish a Snapshot. UI threads only ``post``
intents and read snapshots, so a slow browser can never stall control.

Stop and e-stop are handled the moment they are posted: the waiting loop thread wakes, holds the
robot and goes back to its schedule, so abort latency is far below one tick. If a tick is running,
its command step sees the pending stop and holds instead of moving.
"""

from __future__ import annotations

import queue
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from console.control import intents as I
from console.control.recorder import Recorder, RecordingResult
from console.control.roles import Roles
from console.control.safety import SafetySupervisor
from console.control.snapshot import (
    AutonomyStatus,
    Mode,
    PerceptionView,
    RecordingStatus,
    SafetyStatus,
    Snapshot,
    SnapshotBus,
)
from console.control.timer import LoopTimer
from console.data.frame import EpisodeFrame, EpisodeMeta
from console.errors import UserError
from console.perception.pipeline import PerceptionPipeline, PerceptionResult
from console.perception.prompts import PromptSet
from console.policy.runner import PolicyObservation
from console.robot.model import RobotModel
from console.robot.state import OBJECTS, THUMB_TIP_FRAMES, Phase, RobotState
from console.robot.teleop import TeleopMapper


@dataclass(frozen=True)
class LoopConfig:
    rate_hz: float = 20.0
    jog_timeout_s: float = 0.15  # deadman: a jog not renewed within this stops moving (3 ticks)
    home_speed_fraction: float = 0.3  # of the velocity rating, for ramped moves to poses
    home_tolerance_rad: float = 0.01
    tick_log_size: int = 4000


@dataclass(frozen=True)
class Posted:
    """The answer to ``post``: accepted or why not (shown to the client that asked)."""

    ok: bool
    reason: str | None = None


@dataclass(frozen=True)
class TickRecord:
    """One line of the loop's own log; tests and the abort benchmark read it."""

    tick: int
    t_start: float
    t_command: float  # when the command (or hold) was sent
    mode: str
    held: bool
    event: str | None = None
    t_posted: float | None = None  # for stop events: when the intent was posted


@dataclass
class _Autonomy:
    ticks: int
    trial: dict | None
    tick: int = 0
    last_frame_t: float = 0.0


@dataclass
class _State:
    """Everything the loop mutates; only the control thread touches it."""

    mode: Mode = Mode.HOLD
    q_target: np.ndarray | None = None
    jog: I.Jog | None = None
    jog_expires: float = 0.0
    hand_targets: np.ndarray | None = None  # (2, 3)
    goal_pose: np.ndarray | None = None
    then_autonomous: I.StartAutonomous | None = None
    autonomy: _Autonomy | None = None
    autonomy_ended: str | None = None
    estop: bool = False
    fault: str | None = None
    last_trip: str | None = None
    message: str | None = None
    prompts: PromptSet | None = None
    perception: PerceptionResult | None = None
    last_rgb_id: int = 0
    last_frame_t: float = 0.0
    keypoints_now: np.ndarray | None = None
    keypoints_next: np.ndarray | None = None
    policy_ms: float = 0.0
    last_saved: str | None = None
    last_truth: object | None = None  # SceneTruth of the latest reading (sim), for trial outcomes
    marked_phase: Phase = Phase.APPROACH  # operator marks (real robot)
    skip_command: bool = False
    rgb: np.ndarray | None = None  # the camera image perception used last
    recording_trip: str | None = None  # a trip during the recording now being written
    record_error: str | None = None


class ControlLoop:
    def __init__(
        self,
        robot,
        model: RobotModel,
        safety: SafetySupervisor,
        teleop: TeleopMapper,
        roles: Roles,
        recorder: Recorder,
        pipeline: PerceptionPipeline | None = None,
        policy=None,
        camera=None,
        image_size: tuple[int, int] = (1, 1),
        config: LoopConfig | None = None,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.robot = robot
        self.model = model
        self.safety = safety
        self.teleop = teleop
        self.roles = roles
        self.recorder = recorder
        self.pipeline = pipeline
        self.policy = policy
        self.camera = camera  # a console.perception.camera.Camera used instead of the robot's own image
        self.image_size = image_size  # (H, W) of the camera, for the frames recorded before its first image
        self.config = config or LoopConfig()
        self.clock = clock
        self.dt = 1.0 / self.config.rate_hz
        self.timer = LoopTimer(self.config.rate_hz, clock=clock)
        self.bus = SnapshotBus()
        self.tick_log: deque[TickRecord] = deque(maxlen=self.config.tick_log_size)
        self.finished_recordings: queue.SimpleQueue[RecordingResult] = queue.SimpleQueue()
        self.home = model.pose("dressing_home")
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._stop_lock = threading.Lock()
        self._pending_stops: list[tuple[float, I.Stop | I.EStop]] = []
        self._last_stop_t = -float("inf")  # motion intents queued before this are dropped
        self._wake = threading.Event()
        self._halt = threading.Event()
        self._thread: threading.Thread | None = None
        self._tick = 0
        self.s = _State()

    # ---- called from any thread ----------------------------------------------------------

    def post(self, intent: I.Intent) -> Posted:
        """Queue an intent. Actuation from anyone but the controller is rejected here."""
        if not isinstance(intent, I.ANYONE) and not self.roles.is_controller(intent.client_id):
            return Posted(False, "you are observing: request control first")
        if isinstance(intent, I.IMMEDIATE):
            with self._stop_lock:
                self._pending_stops.append((self.clock(), intent))
            self._wake.set()
            return Posted(True)
        self._queue.put((self.clock(), intent))
        return Posted(True)

    def start(self) -> None:
        if self._thread is not None:
            return
        self._halt.clear()
        self._thread = threading.Thread(target=self._run, name="control-loop", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        self._halt.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        if self.recorder.active:
            self._finish_recording()
        self.recorder.wait()
        for result in self.recorder.poll():
            self._after_recording(result)

    # ---- the control thread ----------------------------------------------------------------

    def _run(self) -> None:
        while not self._halt.is_set():
            deadline = self.timer.next_deadline()
            while True:  # wait for the deadline, serving stops the moment they arrive
                remaining = deadline - self.clock()
                if remaining <= 0 or self._halt.is_set():
                    break
                if self._wake.wait(remaining):
                    self._wake.clear()
                    self._serve_stops(tick_running=False)
            if self._halt.is_set():
                break
            try:
                self.step()
            except Exception as err:  # a bug must not leave the robot moving
                self.robot.hold()
                self.s.mode, self.s.q_target = Mode.HOLD, None
                self.s.message = f"control loop error, holding: {type(err).__name__}: {err}"

    def step(self) -> Snapshot:
        """One tick. The thread calls it on schedule; tests may call it directly."""
        s = self.s
        t0 = self.timer.start_tick()
        state = self.robot.read()
        s.last_truth = state.truth
        if s.q_target is None:
            s.q_target = state.q.copy()
        self.timer.section("read")
        self._serve_stops(tick_running=True)
        self._drain(state)
        self._perceive(state)
        self.timer.section("perception")
        target = self._decide(state)
        self.timer.section("decide")
        held = self._send(state, target)
        t_cmd = self.clock()
        self.timer.section("command")
        self._record(state, held)
        for result in self.recorder.poll():
            self._after_recording(result)
        self.timer.section("record")
        self.tick_log.append(TickRecord(self._tick, t0, t_cmd, s.mode.value, held))
        compute = self.timer.end_tick()
        if compute > self.safety.config.overrun_ticks * self.dt and s.mode in (Mode.TELEOP, Mode.AUTONOMOUS):
            self._trip(f"loop_overrun: tick took {compute * 1e3:.0f} ms")
        snap = self._snapshot(state, t0)
        self.bus.publish(snap)
        self._tick += 1
        return snap

    def _serve_stops(self, tick_running: bool) -> None:
        with self._stop_lock:
            stops, self._pending_stops = self._pending_stops, []
        for t_posted, intent in stops:
            self._last_stop_t = max(self._last_stop_t, t_posted)
            self.robot.hold()
            now = self.clock()
            s = self.s
            s.q_target = None  # re-anchored to the measured angles at the next read
            s.jog = None
            s.hand_targets = s.goal_pose = s.then_autonomous = None
            if s.autonomy is not None:
                s.autonomy_ended = f"aborted: {getattr(intent, 'reason', 'e-stop')}"
                self._end_autonomy()
            if isinstance(intent, I.EStop):
                s.estop = True
                s.mode = Mode.ESTOP
                s.message = "E-STOP latched: clear it to move again"
            elif s.mode != Mode.ESTOP:
                s.mode = Mode.HOLD
                s.message = f"stopped: {intent.reason}"
            if self.recorder.active and s.autonomy is None and isinstance(intent, I.EStop):
                self._finish_recording()
            self.tick_log.append(TickRecord(self._tick, now, now, s.mode.value, True,
                                            event=type(intent).__name__, t_posted=t_posted))

    def _drain(self, state: RobotState) -> None:
        while True:
            try:
                t_posted, intent = self._queue.get_nowait()
            except queue.Empty:
                return
            if isinstance(intent, I.MOTION) and t_posted <= self._last_stop_t:
                continue  # asked for before the stop: a stop cancels what was queued, not just what runs
            try:
                self._apply(intent, state)
            except UserError as err:
                self.s.message = str(err)

    def _motion_allowed(self) -> str | None:
        if self.s.estop:
            return "E-STOP is latched"
        if self.s.fault:
            return f"safety fault: {self.s.fault} (acknowledge it first)"
        return None

    def _apply(self, intent: I.Intent, state: RobotState) -> None:
        s = self.s
        match intent:
            case I.Jog():
                if (why := self._motion_allowed()) or s.autonomy is not None:
                    s.message = why or "autonomous run in progress"
                    return
                s.mode, s.jog = Mode.TELEOP, intent
                s.jog_expires = self.clock() + self.config.jog_timeout_s
                s.hand_targets = None
            case I.SetHandTargets():
                if (why := self._motion_allowed()) or s.autonomy is not None:
                    s.message = why or "autonomous run in progress"
                    return
                tips = self.model.thumb_tips(s.q_target)
                targets = s.hand_targets if s.hand_targets is not None else tips.copy()
                if intent.left is not None:
                    targets[0] = intent.left
                if intent.right is not None:
                    targets[1] = intent.right
                s.mode, s.hand_targets, s.jog = Mode.TELEOP, targets, None
            case I.GoHome() | I.Retreat():
                if why := self._motion_allowed():
                    s.message = why
                    return
                s.goal_pose = self.model.pose(getattr(intent, "pose", "dressing_home"))
                s.mode, s.jog, s.hand_targets = Mode.HOMING, None, None
            case I.ClearEStop():
                if s.estop:
                    s.estop, s.mode, s.message = False, Mode.HOLD, "E-STOP cleared"
            case I.ClearFault():
                if s.fault:
                    s.message, s.fault = f"fault acknowledged: {s.fault}", None
            case I.SetPrompts():
                s.prompts = intent.prompts
                if self.pipeline is not None:
                    self.pipeline.set_prompts(intent.prompts)
            case I.StartRecording():
                kind = intent.meta.get("kind", "demo")
                if kind not in ("demo", "trial"):
                    raise UserError(f"unknown recording kind {kind!r}")
                self._start_recording(intent, state, kind=kind)
            case I.StopRecording():
                self._finish_recording(discard=intent.discard)
            case I.StartAutonomous():
                self._start_autonomy(intent, state)
            case I.UsePolicy():
                if s.autonomy is not None:
                    raise UserError("cannot change the policy during an autonomous run")
                self.policy = intent.runner
                s.message = f"policy: {getattr(intent.runner, 'name', 'none')}"
            case I.ResetScene():
                self._reset_scene(intent)
            case I.MarkPhase():
                s.marked_phase = Phase(intent.phase)

    def _reset_scene(self, intent: I.ResetScene) -> None:
        s = self.s
        if s.mode not in (Mode.HOLD,) or s.autonomy is not None or self.recorder.active:
            raise UserError("reset the scene only while the robot holds (not teleoperating, recording or running)")
        set_condition = getattr(self.robot, "set_condition", None)
        if set_condition is None:
            raise UserError("scene control needs the simulated robot")
        if intent.condition is not None:
            set_condition(intent.condition)
        else:
            self.robot.reset_scene()
        s.q_target = None  # the sim puts the robot back at dressing_home: re-anchor on the next read
        s.skip_command = True  # and send nothing until that read, or we would pull it back
        s.message = "scene reset"

    # ---- modes ---------------------------------------------------------------------------------

    def _decide(self, state: RobotState) -> np.ndarray | None:
        """The target for this tick, or None to hold."""
        s = self.s
        if s.mode in (Mode.HOLD, Mode.ESTOP):
            return None
        if s.mode == Mode.HOMING:
            q_next = self.teleop.move_toward(s.q_target, s.goal_pose, self.config.home_speed_fraction, self.dt)
            if np.max(np.abs(q_next - s.goal_pose)) < self.config.home_tolerance_rad:
                q_next = s.goal_pose.copy()
                s.goal_pose = None
                s.mode = Mode.HOLD
                s.message = "at dressing_home"
                if s.then_autonomous is not None:
                    start, s.then_autonomous = s.then_autonomous, None
                    self._queue.put((self.clock(), start))
            return q_next
        if s.mode == Mode.TELEOP:
            if s.jog is not None and self.clock() <= s.jog_expires:
                q_next, _ = self.teleop.targets(s.q_target, s.jog.jog, s.jog.pattern)
                return q_next
            s.jog = None
            if s.hand_targets is not None:
                frames = dict(zip(THUMB_TIP_FRAMES, s.hand_targets, strict=True))
                return self.teleop.ik.solve(s.q_target, frames, dt=self.dt).q
            return s.q_target
        if s.mode == Mode.AUTONOMOUS:
            return self._autonomous_target(state)
        return None

    def _send(self, state: RobotState, target: np.ndarray | None) -> bool:
        """Command the target through the safety supervisor; return True when the robot holds."""
        s = self.s
        if s.skip_command:
            s.skip_command = False
            return True
        with self._stop_lock:
            stop_pending = bool(self._pending_stops)
        if stop_pending:
            self._serve_stops(tick_running=True)
            target = None
        if target is not None:
            verdict = self.safety.check(state.q, s.q_target, target, state.tau, state.tactile)
            if not verdict.ok:
                self._trip(verdict.reason)
                target = None
        if target is None:
            if s.q_target is None:
                s.q_target = state.q.copy()
            self.robot.command(s.q_target)  # hold where we last aimed: no creep
            return True
        s.q_target = self.robot.command(target)
        return False

    def _trip(self, reason: str) -> None:
        s = self.s
        s.fault = s.last_trip = reason
        if self.recorder.active:
            s.recording_trip = reason
        s.message = f"safety trip: {reason}"
        if s.autonomy is not None:
            s.autonomy_ended = f"fault: {reason}"
            self._end_autonomy()
        s.mode, s.jog, s.hand_targets, s.goal_pose, s.then_autonomous = Mode.HOLD, None, None, None, None
        s.q_target = None  # this tick's (or the next tick's) command holds at the measured angles

    # ---- perception and autonomy ---------------------------------------------------------------

    def _perceive(self, state: RobotState) -> None:
        s = self.s
        rgb, truth = state.rgb, state.truth
        if self.camera is not None:  # a real camera next to the (sim) robot: no ground truth for it
            frame = self.camera.read_latest(max_age_ms=self.safety.config.stale_perception_ms)
            rgb, truth = (frame.rgb if frame is not None else None), None
        if self.pipeline is None or rgb is None or id(rgb) == s.last_rgb_id:
            return
        s.last_rgb_id = id(rgb)
        s.rgb = rgb
        s.perception = self.pipeline.step(rgb, truth)
        if s.perception.error is None:
            s.last_frame_t = state.t
        elif s.autonomy is not None:
            self._trip(f"perception_error: {s.perception.error}")

    def _start_autonomy(self, intent: I.StartAutonomous, state: RobotState) -> None:
        s = self.s
        if why := self._motion_allowed():
            raise UserError(f"cannot start: {why}")
        if self.policy is None:
            raise UserError("cannot start: no policy checkpoint is loaded")
        missing = list(s.prompts.missing()) if s.prompts is not None else list(OBJECTS)
        if missing:
            raise UserError(f"cannot start: click the {' and the '.join(missing)} on the camera image first")
        if not self.safety.check_start_pose(state.q, self.home).ok:
            s.goal_pose, s.then_autonomous, s.mode = self.home.copy(), intent, Mode.HOMING
            s.message = "moving to dressing_home first"
            return
        self.policy.reset()
        s.autonomy = _Autonomy(ticks=intent.ticks, trial=intent.trial, last_frame_t=self.clock())
        s.autonomy_ended = None
        s.mode, s.jog, s.hand_targets = Mode.AUTONOMOUS, None, None
        s.message = "autonomous run started"
        if intent.trial is not None and not self.recorder.active:
            self._start_recording(I.StartRecording(intent.client_id, meta=intent.trial, auto_stop_ticks=0),
                                  state, kind="trial")

    def _autonomous_target(self, state: RobotState) -> np.ndarray | None:
        s, run = self.s, self.s.autonomy
        if state.t - s.last_frame_t > self.safety.config.stale_perception_ms / 1e3:
            self._trip(f"stale_perception: no new mask for {(state.t - s.last_frame_t) * 1e3:.0f} ms")
            return None
        p = s.perception
        idx = self.model.arm_indices
        obs = PolicyObservation(
            masked_depth=p.masked_depth, masks=p.masks, rgb=s.rgb,
            q_arm=state.q[idx], tau_arm=state.tau[idx], tactile=state.tactile,
        )
        t = time.perf_counter()
        out = self.policy.step(obs)
        s.policy_ms = (time.perf_counter() - t) * 1e3
        s.keypoints_now, s.keypoints_next = out.keypoints_now, out.keypoints_next
        target = s.q_target.copy()
        target[idx] = out.q_arm_next
        # The policy proposes; limits are enforced by clipping its step to the velocity rating.
        step = np.clip(target - s.q_target, -self.safety.max_step, self.safety.max_step)
        run.tick += 1
        if run.tick >= run.ticks:
            s.autonomy_ended = "completed"
            self._end_autonomy()
            s.mode = Mode.HOLD
        return s.q_target + step

    def _end_autonomy(self) -> None:
        s = self.s
        run, s.autonomy = s.autonomy, None
        if run is not None and run.trial is not None and self.recorder.active:
            self._finish_recording(outcome={"ended": s.autonomy_ended})

    # ---- recording ------------------------------------------------------------------------------

    def _start_recording(self, intent: I.StartRecording, state: RobotState, kind: str = "demo") -> None:
        meta = EpisodeMeta(kind=kind, joint_names=list(self.model.joint_names), source="teleop")
        for key, value in intent.meta.items():
            if hasattr(meta, key):
                setattr(meta, key, value)
        meta.prompts = self.s.prompts.to_json() if self.s.prompts is not None else {}
        folder = "demos" if kind == "demo" else f"trials/{intent.meta.get('participant', 'adhoc')}"
        if kind == "trial":
            meta.source = "policy" if self.s.autonomy is not None else "teleop"
            meta.outcome = {"trial": {k: v for k, v in intent.meta.items() if not hasattr(meta, k)}}
        self.s.marked_phase = Phase.APPROACH  # marks from the last run must not label this one
        self.s.recording_trip = None
        path = self.recorder.start(meta, intent.auto_stop_ticks, folder=folder)
        self.s.record_error = None
        self.s.message = f"recording {path.name}"

    def _finish_recording(self, discard: bool = False, outcome: dict | None = None) -> None:
        if not self.recorder.active:
            return
        outcome = dict(outcome or {})
        truth = self.s.last_truth
        if truth is not None:
            outcome.update(insert_success=truth.insert_success, dress_success=truth.dress_success,
                           failure=truth.failure, phase=int(truth.phase))
        if self.s.recording_trip:
            outcome["safety_trip"] = self.s.recording_trip
        path = self.recorder.stop(discard=discard, outcome=outcome)
        self.s.message = f"{'discarding' if discard else 'saving'} {path.name}"

    def _after_recording(self, result: RecordingResult) -> None:
        s = self.s
        self.finished_recordings.put(result)
        if result.error:
            s.record_error = result.error
            s.message = result.error
            if s.mode not in (Mode.HOLD, Mode.ESTOP):
                self._trip(f"recording_failed: {result.error}")
        elif result.path is not None:
            s.last_saved = str(result.path)
            s.message = f"saved {result.path.name} ({result.frames} ticks)"
        else:
            s.message = f"discarded ({result.frames} ticks)"

    def _record(self, state: RobotState, held: bool) -> None:
        if not self.recorder.active:
            return
        s, idx = self.s, self.model.arm_indices
        p = s.perception
        rgb = s.rgb if s.rgb is not None else state.rgb
        h, w = rgb.shape[:2] if rgb is not None else self.image_size
        rgb = rgb if rgb is not None else np.zeros((h, w, 3), np.uint8)
        masks = p.masks if p is not None and p.masks.shape[1:] == (h, w) else np.zeros((len(OBJECTS), h, w), bool)
        depth = p.depth if p is not None and p.depth.shape == (h, w) else np.zeros((h, w), np.float32)
        phase = state.truth.phase if state.truth is not None else s.marked_phase
        frame = EpisodeFrame(
            t=state.t, rgb=rgb, masks=masks, depth=depth,
            q=state.q[idx].astype(np.float32), tau=state.tau[idx].astype(np.float32),
            tactile=state.tactile.astype(np.float32), command=s.q_target[idx].astype(np.float32),
            q_all=state.q.astype(np.float32), phase=int(phase), mode=s.mode.value,
        )
        result = self.recorder.append(frame)
        if result is not None:
            self._after_recording(result)
        elif self.recorder.due:
            self._finish_recording()

    # ---- publishing -------------------------------------------------------------------------------

    def _snapshot(self, state: RobotState, t0: float) -> Snapshot:
        s = self.s
        p = s.perception
        run = s.autonomy
        rec = self.recorder
        return Snapshot(
            tick=self._tick, t=t0, mode=s.mode, q=state.q,
            q_target=s.q_target if s.q_target is not None else state.q, tau=state.tau,
            tactile=state.tactile, thumb_tips=self.model.thumb_tips(state.q),
            hand_targets=None if s.hand_targets is None else s.hand_targets.copy(),
            phase=state.truth.phase if state.truth is not None else s.marked_phase,
            loop=self.timer.stats() if self._tick % 10 == 0 or self.bus.latest() is None else self.bus.latest().loop,
            controller_id=self.roles.controller,
            safety=SafetyStatus(s.estop, s.fault, s.last_trip),
            recording=RecordingStatus(rec.active, rec.frames, rec.auto_stop_ticks,
                                      str(rec.path) if rec.path else None, s.last_saved, s.record_error),
            autonomy=AutonomyStatus(
                active=run is not None, tick=run.tick if run else 0, ticks=run.ticks if run else 0,
                checkpoint=getattr(self.policy, "name", None), ended=s.autonomy_ended,
                keypoints_now=s.keypoints_now, keypoints_next=s.keypoints_next, policy_ms=s.policy_ms,
            ),
            perception=PerceptionView(
                frame_index=p.frame_index if p else -1, rgb=s.rgb if s.rgb is not None else state.rgb,
                masks=p.masks if p else None, depth=p.depth if p else None,
                latency_ms=p.latency_ms if p else 0.0, error=p.error if p else None,
                depth_m=getattr(state.truth, "depth_m", None),
            ),
            prompts=s.prompts.to_json() if s.prompts is not None else {},
            message=s.message,
        )
