"""``SimRobot``: the simulated AIREC behind the same Robot interface as the real one (``--robot sim``).

Two clocks, chosen at construction:
- ``realtime=True`` (the console): like a real robot's controller, the sim steps its own world at
  20 Hz in a physics thread toward the latest target; ``command`` only hands the target over, so the
  console's tick costs what it will cost on the real robot.
- ``realtime=False`` (evaluation, demos, tests stepping the loop by hand): each ``command`` is one
  20 Hz tick of the joints and the scene, deterministic.

A camera thread renders the latest world state at about 20 Hz (when someone uses the camera, see
``set_camera_active``; with ``camera_process=True``, the console's choice, the ray casting runs in a
process of its own, see camera_process.py), so a tick never waits for it; ``read`` returns the latest rendered
image together with the object ids and depth rendered from the same state. Scene changes from the
console (other threads) are queued and applied at the next physics step.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from console.robot.interface import Robot
from console.robot.state import Phase, RobotState, SceneTruth
from console.sim.camera_process import CameraProcess
from console.sim.joints import DT, JointServo
from console.sim.judge import episode_flags
from console.sim.render import Renderer, check_width, image_height
from console.sim.scene import SceneCondition, footrest_shape
from console.sim.shapes import Shape
from console.sim.world import DressingWorld, SceneFrame, render_frame, sock_shapes
from console.threads import lower_priority

RENDER_PERIOD_S = 0.05
MAX_CATCH_UP_STEPS = 5  # realtime physics catches up at most 250 ms of missed steps


@dataclass(frozen=True)
class SceneView:
    """The scene as the console's 3D view draws it (world frame, m).

    ``foot`` and ``sock`` are shapes (see console/sim/shapes.py); the opening's centre (3,), width,
    the phase and progress (m past the toe tip) and the failure, if any; ``covered_fraction`` of the
    sock path (0 before the toe, 1 at the ankle).
    """

    condition: SceneCondition
    foot: tuple[Shape, ...]
    footrest: Shape
    sock: tuple[Shape, ...]
    opening_centre: np.ndarray
    opening_width: float
    phase: Phase
    progress: float
    covered_fraction: float
    failure: str | None


class SimRobot(Robot):
    """Simulated robot; with a ``DressingWorld`` it also carries the foot, the sock and the camera."""

    def __init__(self, model, world: DressingWorld | None = None, camera_size: tuple[int, int] = (128, 96),
                 render: bool = True, realtime: bool = False, camera_process: bool = False) -> None:
        self.model = model
        self._world = world
        self._servo = JointServo(model, DT)
        self._lock = threading.Lock()  # guards the pending ops, the target and the latest frame/image
        self._world_lock = threading.Lock()  # one writer of the world at a time (physics step or reset)
        self._pending: list[tuple[str, object]] = []
        w = check_width(int(camera_size[0]))
        self.camera_size = (w, int(camera_size[1]) if camera_size[1] else image_height(w))
        q0 = model.pose("dressing_home")
        self._q = q0.copy() if world is None else world.last.q.copy()
        self._dq = np.zeros(model.n)
        self._target = self._q.copy()
        zero = np.zeros(model.n)
        self._tau = model.inverse_dynamics(self._q, zero, zero)
        self._image: tuple | None = None  # (rgb, ids, depth) rendered from one state
        self._frame: SceneFrame | None = world.frame() if world is not None else None
        self._frame_seq = 0
        self._min_seq = 0  # images rendered from frames before the last reset are stale
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._camera_active = True
        self._camera_process_wanted = camera_process  # ray casting in its own process (the console)
        self._camera_process: CameraProcess | None = None
        self._threads: list[threading.Thread] = []
        self.render_errors = 0
        self.realtime = realtime
        if world is not None and render:
            self._threads.append(threading.Thread(target=self._render_loop, name="sim-camera", daemon=True))
        if realtime:
            self._threads.append(threading.Thread(target=self._physics_loop, name="sim-physics", daemon=True))
        for thread in self._threads:
            thread.start()

    # ------------------------------------------------------------------ Robot interface (control thread)
    def read(self) -> RobotState:
        self._apply_pending()  # a reset asked for by the control thread is in effect before it reads
        t = time.monotonic()
        w = self._world
        with self._lock:
            image = self._image
            if w is None:
                return RobotState(t, self._q.copy(), self._dq.copy(), self._tau.copy(), np.zeros(2))
            s = w.last  # replaced (never mutated) by each step: one consistent state
        rgb, ids, depth = image if image is not None else (None, None, None)
        insert, dress = episode_flags(s.sock)
        truth = SceneTruth(ids, s.sock.phase, float(s.sock.progress), s.sock.failure, insert, dress, depth)
        return RobotState(t, s.q.copy(), s.dq.copy(), s.tau.copy(), s.tactile.copy(), rgb, truth)

    def command(self, q_target: np.ndarray) -> np.ndarray:
        """Aim at ``q_target`` (clipped to the joint limits); returns the clipped target.

        Lockstep: one tick of the world now. Realtime: the physics thread steps toward it."""
        target = self._servo.clip_target(q_target)
        with self._lock:
            self._target = target
        if not self.realtime:
            self._apply_pending()
            self._step_physics(target)
        return target.copy()

    def hold(self) -> None:
        """Target := measured q (lockstep: and tick once toward it; the robot keeps living while held)."""
        with self._lock:
            q = self._world.last.q.copy() if self._world is not None else self._q.copy()
        self.command(q)

    def set_camera_active(self, active: bool) -> None:
        """Render only while someone uses the camera (a browser, a recording, a run): idle costs nothing."""
        self._camera_active = bool(active)
        if active:
            self._wake.set()

    def close(self) -> None:
        self._stop.set()
        self._wake.set()
        for thread in self._threads:
            thread.join(timeout=5.0)
        self._threads = []

    def _step_physics(self, target: np.ndarray) -> None:
        """One 20 Hz tick of the joints (and of the scene) toward ``target``."""
        if self._world is None:
            q = self._servo.step(self._q, target)
            dq = (q - self._q) / DT
            ddq = (dq - self._dq) / DT
            tau = self.model.inverse_dynamics(q, dq, ddq)
            with self._lock:
                self._q, self._dq, self._tau = q, dq, tau
            return
        with self._world_lock:
            s = self._world.step(target)
            frame = self._world.frame()
        with self._lock:
            self._q, self._dq, self._tau = s.q, s.dq, s.tau
            self._frame = frame
            self._frame_seq += 1
        self._wake.set()

    def _physics_loop(self) -> None:
        """Realtime: the robot's own controller, on absolute 20 Hz deadlines.

        A starved thread (a loaded machine) catches up on the steps it missed, up to
        ``MAX_CATCH_UP_STEPS``, so the simulated joints keep real time as a real robot's would and the
        console's targets never run away from the measured angles; beyond that it drops the backlog."""
        due = time.monotonic()
        while not self._stop.is_set():
            steps = 0
            while due <= time.monotonic() and steps < MAX_CATCH_UP_STEPS:
                self._apply_pending()
                with self._lock:
                    target = self._target
                self._step_physics(target)
                due += DT
                steps += 1
            if due <= time.monotonic():
                due = time.monotonic() + DT
            self._stop.wait(max(0.0, due - time.monotonic()))

    # ------------------------------------------------------------------ scene control (any thread)
    @property
    def world(self) -> DressingWorld | None:
        return self._world

    def set_condition(self, condition: SceneCondition) -> None:
        """Queue a new scene condition; applied (with a scene reset, and the next seed: a new trial)
        at the next read/command."""
        if not isinstance(condition, SceneCondition):
            raise TypeError("set_condition needs a SceneCondition")
        with self._lock:
            self._pending.append(("condition", condition))

    def reset_scene(self, seed: int | None = None) -> None:
        """Queue a scene reset: fresh sock in the hands, robot back at dressing_home. Without a seed
        the next one (the last seed + 1), so each reset is a new trial with its own variation."""
        with self._lock:
            self._pending.append(("reset", seed))

    def scene_view(self) -> SceneView | None:
        """The latest foot and sock for the 3D view (None without a scene). Safe from any thread."""
        with self._lock:
            frame = self._frame
        w = self._world
        if frame is None or w is None:
            return None
        same = (w.condition, w.variation) == (frame.condition, frame.variation)
        foot = w.foot if same else type(w.foot).of(frame.condition, frame.variation)
        sock = frame.sock
        return SceneView(
            condition=frame.condition,
            foot=tuple(foot.shapes(frame.T_world_foot, frame.variation.skin(frame.condition))),
            footrest=footrest_shape(),
            sock=tuple(sock_shapes(foot, frame.T_world_foot, frame.thumbs, sock, frame.variation)),
            opening_centre=frame.thumbs.mean(axis=0),
            opening_width=float(sock.width),
            phase=sock.phase,
            progress=float(sock.progress),
            covered_fraction=float(np.clip(sock.progress / foot.s_end, 0.0, 1.0)),
            failure=sock.failure,
        )

    def _apply_pending(self) -> None:
        with self._lock:
            ops, self._pending = self._pending, []
        if not ops or self._world is None:
            return
        w = self._world
        condition, seed = w.condition, w.seed + 1
        for kind, value in ops:
            if kind == "condition":
                condition = value
            elif value is not None:
                seed = value
        with self._world_lock:
            s = w.reset(condition, seed)
            frame = w.frame()
        with self._lock:
            self._q, self._dq, self._tau, self._target = s.q.copy(), s.dq.copy(), s.tau.copy(), s.q.copy()
            self._frame = frame
            self._frame_seq += 1
            self._min_seq = self._frame_seq
            self._image = None
        self._wake.set()

    # ------------------------------------------------------------------ camera thread
    def _open_renderer(self):
        """A function SceneFrame -> (rgb, ids, depth): in a camera process when asked, else in this thread."""
        if self._camera_process_wanted:
            try:
                self._camera_process = CameraProcess(self.model.urdf_path, *self.camera_size)
                return self._camera_process.render
            except (RuntimeError, OSError):
                self.render_errors += 1  # rendering goes on in this thread
        renderer = Renderer(*self.camera_size)

        def render(frame: SceneFrame):
            res = render_frame(self.model, frame, renderer)
            return res.rgb, res.object_ids, res.depth_m

        return render

    def _render_loop(self) -> None:
        lower_priority()
        render = self._open_renderer()
        done_seq = -1
        while not self._stop.is_set():
            self._wake.wait(RENDER_PERIOD_S)
            self._wake.clear()
            with self._lock:
                frame, seq = self._frame, self._frame_seq
            if frame is None or seq == done_seq or not self._camera_active:
                continue
            t0 = time.monotonic()
            try:
                image = render(frame)
            except Exception:  # a broken frame must not kill the camera; count it for the status strip
                self.render_errors += 1
                continue
            with self._lock:
                if seq >= self._min_seq:
                    self._image = image
            done_seq = seq
            rest = RENDER_PERIOD_S - (time.monotonic() - t0)
            if rest > 0:
                self._stop.wait(rest)
        if self._camera_process is not None:
            self._camera_process.close()
