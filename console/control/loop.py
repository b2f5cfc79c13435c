"""The 20 Hz control loop: the only code that commands the robot.

``step()`` is one tick: read the robot -> serve stops, drain intents -> take the latest perception
-> the mode's target -> safety check -> command (or hold) -> record -> publish a Snapshot. UI threads
only ``post`` intents and read snapshots; perception runs in its own worker and never makes a tick
wait. Stops are served the moment they are posted (inbox.py). Modes live in ``modes/``, intent
handlers in ``handlers.py``, the loop's settings in ``settings.py``.
"""

from __future__ import annotations

import queue
import threading
import time
from collections import deque
from collections.abc import Callable

import numpy as np

from console.control import intents as I
from console.control.camera_feed import CameraFeed
from console.control.handlers import HANDLERS, serve_stop, start_refusal
from console.control.inbox import IntentInbox
from console.control.intents import Posted
from console.control.modes import Autonomy, ControlMode, Hold, Homing, TickInput
from console.control.outcome import EndReason, RunEnd, SafetyRule, Trip, Tripped
from console.control.publish import build_snapshot
from console.control.recorder import Recorder, RecordingResult
from console.control.recording import RecordingSession
from console.control.roles import Roles
from console.control.safety import SafetySupervisor
from console.control.settings import LoopConfig
from console.control.snapshot import Mode, Snapshot, SnapshotBus, TickRecord
from console.control.timer import LoopTimer
from console.errors import UserError
from console.perception.prompts import PromptSet
from console.perception.worker import PerceptionWorker
from console.policy.runner import Policy
from console.robot.model import RobotModel
from console.robot.state import Phase, RobotState
from console.robot.teleop import TeleopMapper
from console.threads import realtime_priority


class ControlLoop:
    def __init__(self, robot, model: RobotModel, safety: SafetySupervisor, teleop: TeleopMapper, roles: Roles,
                 recorder: Recorder, perception: PerceptionWorker | None = None, policy: Policy | None = None,
                 camera=None, image_size: tuple[int, int] = (1, 1), config: LoopConfig | None = None,
                 clock: Callable[[], float] = time.monotonic, watched: Callable[[], bool] | None = None):
        self.robot, self.model, self.safety, self.teleop, self.roles = robot, model, safety, teleop, roles
        self.perception = perception
        self.feed = CameraFeed(robot, perception, camera, safety.config.stale_perception_ms, watched)
        self.policy = policy  # the policy the next autonomous run uses (UsePolicy swaps it)
        self.config = config or LoopConfig()
        self.clock = clock
        self.dt = 1.0 / self.config.rate_hz
        self.timer = LoopTimer(self.config.rate_hz, clock=clock)
        self.bus = SnapshotBus()
        self.tick_log: deque[TickRecord] = deque(maxlen=self.config.tick_log_size)
        self.finished_recordings: queue.SimpleQueue[RecordingResult] = queue.SimpleQueue()
        self.recording = RecordingSession(recorder, list(model.joint_names), model.arm_indices, image_size)
        self.home = model.pose("dressing_home")
        self.inbox = IntentInbox(clock)
        self.stops = self.inbox.stops
        self._halt = threading.Event()
        self._thread: threading.Thread | None = None
        self.realtime = False  # the control thread runs in the real-time class (LoopConfig.realtime_priority)
        self.tick = 0
        # What the control thread keeps between ticks (only it writes these).
        self.mode: ControlMode = Hold()
        self.run: Autonomy | None = None  # the latest autonomous run, kept after it ended for the display
        self.q_target: np.ndarray | None = None  # the last target sent; None = re-anchor on the next read
        self.estop = False
        self.fault: Trip | None = None  # latched until the controller acknowledges it
        self.last_trip: Trip | None = None
        self.message: str | None = None
        self.prompts: PromptSet | None = None
        self.last_truth = None  # SceneTruth of the latest reading (sim), for trial outcomes
        self.marked_phase = Phase.APPROACH  # operator marks (real robot)
        self.skip_command = False
        self._robot_fault = False  # the last reading carried a backend fault (its angles were stale)

    @property
    def recorder(self) -> Recorder:
        return self.recording.recorder

    @property
    def running(self) -> Autonomy | None:
        """The autonomous run in progress, if any."""
        return self.run if self.run is not None and self.run.active else None

    # ---- called from any thread ----------------------------------------------------------

    def post(self, intent: I.Intent) -> Posted:
        """Queue an intent. Actuation from anyone but the controller is rejected here."""
        if not isinstance(intent, I.ANYONE) and not self.roles.is_controller(intent.client_id):
            return Posted(False, "you are observing: request control first")
        self.inbox.put(intent)
        return Posted(True)

    def start(self) -> None:
        if self._thread is not None:
            return
        if self.perception is not None:
            self.perception.start()
        self._halt.clear()
        self._thread = threading.Thread(target=self._run, name="control-loop", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        """Stop ticking (the robot holds its last target), finish the recording, stop perception."""
        self._halt.set()
        self.stops.wake()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        self.finish_recording()
        self.recorder.wait()
        for result in self.recording.poll():
            self._after_recording(result)
        if self.perception is not None:
            self.perception.stop()

    # ---- the control thread ----------------------------------------------------------------

    def _run(self) -> None:
        self.realtime = self.config.realtime_priority and realtime_priority()
        while not self._halt.is_set():
            self.stops.sleep_until(self.timer.next_deadline(), self.clock, self._serve_stops, self._halt)
            if self._halt.is_set():
                break
            try:
                self.step()
            except Exception as err:  # a bug must not leave the robot moving
                self.robot.hold()
                self.q_target = None
                self.switch(Hold())
                self.message = f"control loop error, holding: {type(err).__name__}: {err}"

    def step(self) -> Snapshot:
        """One tick. The thread calls it on schedule; tests may call it directly."""
        t0 = self.timer.start_tick()
        state = self.robot.read()
        self.last_truth = state.truth
        if self._robot_fault and state.fault is None:  # the link is back: anchor the hold at fresh angles,
            self.q_target = None  # never at the stale ones of the outage (the robot may have moved meanwhile)
        self._robot_fault = state.fault is not None
        if self._robot_fault and self.fault is None:  # latched like any trip; re-latched while it lasts
            self.trip(Trip(SafetyRule.ROBOT_LINK, state.fault))
        if self.q_target is None:
            self.q_target = state.q.copy()
        self.timer.section("read")
        self._serve_stops()
        self._drain(state)
        self.timer.section("intents")
        waiting_run = isinstance(self.mode, Homing) and self.mode.then is not None
        self.feed.update(state, needed=self.recording.active or self.running is not None or waiting_run)
        self.timer.section("perception")
        target = self._mode_target(state)
        self.timer.section("mode")
        held = self._send(state, target)
        t_cmd = self.clock()
        self.timer.section("command")
        self._record(state)
        self.timer.section("record")
        snap = build_snapshot(self, state, t0)
        self.timer.section("publish")
        self.tick_log.append(TickRecord(self.tick, t0, t_cmd, self.mode.kind.value, held))
        compute = self.timer.end_tick()
        if compute > self.safety.config.overrun_ticks * self.dt and self.mode.kind in (Mode.TELEOP, Mode.AUTONOMOUS):
            self.trip(Trip(SafetyRule.LOOP_OVERRUN, f"tick took {compute * 1e3:.0f} ms"))
            snap = build_snapshot(self, state, t0)
        self.bus.publish(snap)
        self.feed.hand_over()
        self.tick += 1
        return snap

    def _serve_stops(self) -> None:
        for t_posted, intent in self.stops.take():
            serve_stop(self, intent, t_posted)

    def _drain(self, state: RobotState) -> None:
        for intent in self.inbox.drain():
            try:
                HANDLERS[type(intent)](self, intent, state)
            except UserError as err:
                self.message = str(err)

    def _mode_target(self, state: RobotState) -> np.ndarray | None:
        mode = self.mode
        try:
            target = mode.target(TickInput(state, self.q_target, self.feed.seen, self.feed.seen_ok_t, self.clock()))
        except Tripped as tripped:
            self.trip(tripped.trip)
            return None
        if mode.finished is not None:
            self.hold(mode.finished, RunEnd(EndReason.COMPLETED))
            if isinstance(mode, Homing) and mode.then is not None:
                self.inbox.put(mode.then)  # the start that waited for this move
        return target

    def _send(self, state: RobotState, target: np.ndarray | None) -> bool:
        """Command the target through the safety supervisor; return True when the robot holds."""
        if self.skip_command:
            self.skip_command = False
            return True
        if self.stops.pending():
            self._serve_stops()
            target = None
        if target is not None:
            verdict = self.safety.check(state.q, self.q_target, target, state.tau, state.tactile)
            if not verdict.ok:
                self.trip(verdict.trip)
                target = None
        if target is None:
            if self.q_target is None:
                self.q_target = state.q.copy()
            self.robot.command(self.q_target)  # hold where we last aimed: no creep
            return True
        self.q_target = self.robot.command(target)
        return False

    def _record(self, state: RobotState) -> None:
        phase = state.truth.phase if state.truth is not None else self.marked_phase
        for result in self.recording.record(state, self.feed.seen, self.feed.camera_rgb, self.q_target,
                                            self.mode.kind.value, int(phase)):
            self._after_recording(result)

    # ---- what modes and handlers use (control thread) -----------------------------------------

    def start_refusal(self, prompts: PromptSet | None = None) -> str | None:
        """Why an autonomous run may not start now (None: it may); any thread may ask, the loop decides."""
        return start_refusal(self, prompts if prompts is not None else self.prompts)

    def switch(self, mode: ControlMode, end: RunEnd | None = None) -> None:
        """Leave the current mode (saying why) and enter ``mode``: the one place modes change."""
        old, self.mode = self.mode, mode
        if old is mode:
            return
        old.exit(end)
        if isinstance(old, Autonomy) and old.trial is not None:
            self.finish_recording(end=old.ended)
        if isinstance(mode, Autonomy):
            self.run = mode
        mode.enter()

    def hold(self, message: str, end: RunEnd | None = None) -> None:
        self.switch(Hold(), end)
        self.message = message

    def trip(self, trip: Trip) -> None:
        """A safety rule fired: hold on this tick and latch the fault."""
        self.fault = self.last_trip = trip
        self.recording.note_trip(trip)
        self.hold(f"safety trip: {trip}", RunEnd(EndReason.FAULT, trip=trip))
        self.q_target = None  # this tick's (or the next tick's) command holds at the measured angles

    def finish_recording(self, discard: bool = False, end: RunEnd | None = None) -> None:
        path = self.recording.finish(self.last_truth, end=end, discard=discard)
        if path is not None:
            self.message = f"{'discarding' if discard else 'saving'} {path.name}"

    def _after_recording(self, result: RecordingResult) -> None:
        self.finished_recordings.put(result)
        self.message = self.recording.collect(result)
        if result.error and self.mode.kind not in (Mode.HOLD, Mode.ESTOP):
            self.trip(Trip(SafetyRule.RECORDING_FAILED, result.error))
