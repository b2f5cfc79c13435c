"""``RosRobot``: the real Dry-AIREC behind the Robot interface, over a ``RosTransport`` by a robot profile.

The transport's threads store the latest joint state, tactile array and camera frame; the control
thread's ``read`` copies them out and ``command`` streams one JointTrajectory per profile group (one
point, ``time_from_start`` = one tick) to the robot's online joint trajectory controllers. This class
sends only what the control loop commands, and the loop has passed every target through the safety
supervisor.

Faults are counted in ticks (one ``read`` per tick): no new joint state for
``joint_state_stale_ticks``, no new image for ``camera_stale_ticks``, or a lost connection set
``RobotState.fault``, and the loop latches it as a trip and holds. While the fault lasts nothing is
published: the measured angles are stale, so "hold here" could mean "go back there"; the robot's
trajectory controllers hold the last point they were sent (ros_control's joint trajectory controller
keeps the final setpoint once a trajectory ends, one tick after our stream stops). The fault clears
here only with a joint state that arrived after it began; it stays latched in the loop until the
operator acknowledges it, and the loop anchors its hold at those fresh angles, never at the stale ones:
reconnecting never resumes motion by itself, nor sends the robot back to where it was.

The profile's aligned depth is for bag import; live, depth comes from ``--depth dam``.
``read_only``: subscribe and show everything, never advertise or publish (bring-up, shadowing a lab's
own teleop); ``command`` then reports the measured angles as what was sent.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

from console.errors import UserError
from console.robot.interface import Robot
from console.robot.model import RobotModel
from console.robot.ros import images
from console.robot.ros.messages import (
    CameraInfo,
    CompressedImage,
    Float64MultiArray,
    Header,
    Image,
    JointState,
    JointTrajectory,
    JointTrajectoryPoint,
)
from console.robot.ros.profile import RobotProfile
from console.robot.ros.transport import RosTransport
from console.robot.state import RobotState

TYPE_CHECK_TIMEOUT_S = 1.0  # per topic, bounded by the connect timeout in all


class RosRobot(Robot):
    def __init__(self, model: RobotModel, profile: RobotProfile, transport: RosTransport, read_only: bool = False,
                 camera_width: int = 192, clock: Callable[[], float] = time.monotonic) -> None:
        profile.check_joints(model.joint_names)
        self.model, self.profile, self.transport, self.read_only = model, profile, transport, read_only
        self.camera_width = camera_width
        self.clock = clock
        self.dt = 1.0 / profile.command_rate_hz
        self._index = {n: i for i, n in enumerate(model.joint_names)}
        self._groups = [(g, np.array([self._index[j] for j in g.joints]), tuple(profile.robot_name(j) for j in g.joints))
                        for g in profile.groups]
        self._lock = threading.Lock()
        self._q = model.pose("dressing_home")  # joints the robot never reports keep this (display only)
        self._dq = np.zeros(model.n)
        self._tau = np.zeros(model.n)
        self._tactile = np.zeros(2)
        self._measured: set[str] = set()
        self._js_count = 0
        self._image_msg: CompressedImage | Image | None = None
        self._image_count = 0
        self._image_error: str | None = None
        self._rgb: np.ndarray | None = None
        self._rgb_count = -1
        self.info: CameraInfo | None = None
        self.camera_size: tuple[int, int] = (camera_width, camera_width * 3 // 4)
        self._camera_active = True
        # control thread only
        self._ticks_js = 0  # ticks since a new joint state
        self._ticks_image = 0
        self._seen_js = 0
        self._seen_image = 0
        self.fault: str | None = None
        self.faults: list[tuple[int, int, str]] = []  # (tick, ticks since the last joint state, why) as each began
        self.published = 0  # commands sent (messages), for diagnostics and tests
        self._tick = 0
        self._js_at_fault = -1  # joint states received when the current fault began

    # ---- connecting ------------------------------------------------------------------------------

    def connect(self) -> RosRobot:
        """Reach the robot, check topic types, subscribe, wait for the first joint state (and image).

        Everything is bounded by the profile's connect timeout; each problem is a one-line UserError."""
        timeout = self.profile.safety.connect_timeout_s
        deadline = time.monotonic() + timeout
        self.transport.connect(timeout)
        try:
            p = self.profile
            self.transport.subscribe(p.joint_states, self._on_joint_state)
            if p.tactile is not None:
                self.transport.subscribe(p.tactile.topic, self._on_tactile)
            if p.camera is not None:
                self.transport.subscribe(p.camera.image, self._on_image, sensor=True)
                if p.camera.info is not None:
                    self.transport.subscribe(p.camera.info, self._on_info)
            try:
                self._wait(deadline, lambda: self._js_count > 0, f"no joint state on {p.joint_states.name} within "
                           f"{timeout:g} s (is the robot's driver running?)")
            except UserError:
                self.check_types(time.monotonic() + timeout)  # a topic of another type is the likelier cause
                raise
            self.check_types(deadline)
            missing = [j for j in p.commanded_joints if p.robot_name(j) not in self._measured]
            if missing:
                raise UserError(f"{p.joint_states.name} does not report {missing[0]} (and {len(missing) - 1} more "
                                f"commanded joints): fix the robot profile {p.source}")
            if p.camera is not None:
                self._wait(deadline, lambda: self._image_count > 0 or self._image_error is not None,
                           f"no image on {p.camera.image.name} within {timeout:g} s")
                if self._image_error is not None:
                    raise UserError(f"{p.camera.image.name}: {self._image_error}")
                self._decode_latest()
            if not self.read_only:
                for g, _, _ in self._groups:
                    self.transport.advertise(g.topic)
        except BaseException:
            self.transport.close()
            raise
        return self

    def _wait(self, deadline: float, ready: Callable[[], bool], problem: str) -> None:
        while not ready():
            if time.monotonic() >= deadline:
                raise UserError(problem)
            time.sleep(0.01)

    def check_types(self, deadline: float) -> None:
        """Each topic the robot's graph knows must carry the profile's type (unknown topics pass)."""
        for key, topic in self.profile.topics():
            left = max(0.05, min(TYPE_CHECK_TIMEOUT_S, deadline - time.monotonic()))
            kind = self.transport.topic_type(topic.name, left)
            if kind is not None and kind != topic.type:
                raise UserError(f"topic {topic.name} carries {kind} on the robot, the robot profile ({key}) says "
                                f"{topic.type}")

    # ---- transport threads -----------------------------------------------------------------------

    def _on_joint_state(self, msg: JointState) -> None:
        with self._lock:
            for k, name in enumerate(msg.name):
                i = self._index.get(self.profile.our_name(name))
                self._measured.add(name)
                if i is None or k >= len(msg.position):
                    continue
                self._q[i] = msg.position[k]
                if k < len(msg.velocity):
                    self._dq[i] = msg.velocity[k]
                if k < len(msg.effort):
                    self._tau[i] = msg.effort[k]
            self._js_count += 1

    def _on_tactile(self, msg: Float64MultiArray) -> None:
        try:
            forces = self.profile.tactile.newtons(msg.data)
        except IndexError:
            return  # shorter than the index map: no reading (the profile is wrong; the array says so)
        with self._lock:
            self._tactile = forces

    def _on_image(self, msg: CompressedImage | Image) -> None:
        with self._lock:
            self._image_msg = msg
            self._image_count += 1
        if self._camera_active:  # decoded here, on the transport's thread: never on the tick
            self._decode_latest()

    def _on_info(self, msg: CameraInfo) -> None:
        with self._lock:
            self.info = msg

    def _decode_latest(self) -> None:
        """Decode the newest image once, at the console's camera size (on arrival, while the camera is used)."""
        import cv2

        with self._lock:  # claimed under the lock: each frame is decoded once, whichever thread gets it
            msg, count = self._image_msg, self._image_count
            if msg is None or count == self._rgb_count:
                return
            self._rgb_count = count
        try:
            rgb = images.rgb_from_message(msg)
        except ValueError as err:
            self._image_error = str(err)
            return
        self._image_error = None
        h, w = rgb.shape[:2]
        size = (self.camera_width, max(1, round(self.camera_width * h / w)))
        if self._rgb is None:
            self.camera_size = size
        self._rgb = rgb if (w, h) == self.camera_size else cv2.resize(rgb, self.camera_size, interpolation=cv2.INTER_AREA)

    # ---- the control thread ----------------------------------------------------------------------

    def read(self) -> RobotState:
        with self._lock:
            q, dq, tau, tactile = self._q.copy(), self._dq.copy(), self._tau.copy(), self._tactile.copy()
            js, img = self._js_count, self._image_count
        self._ticks_js = 0 if js != self._seen_js else self._ticks_js + 1
        self._ticks_image = 0 if img != self._seen_image else self._ticks_image + 1
        self._seen_js, self._seen_image = js, img
        fault = self._fault()
        if fault is None and self.fault is not None and js == self._js_at_fault:
            fault = self.fault  # cleared only by a joint state that arrived after the fault began
        if fault is not None and self.fault is None:
            self.faults.append((self._tick, self._ticks_js, fault))
            self._js_at_fault = js
        self.fault = fault
        self._tick += 1
        return RobotState(self.clock(), q, dq, tau, tactile, self._rgb, fault=self.fault)

    def _fault(self) -> str | None:
        p, s = self.profile, self.profile.safety
        if not self.transport.connected:
            return f"connection to the robot ({self.transport.url}) lost"
        if self._ticks_js >= s.joint_state_stale_ticks:
            return f"no joint state on {p.joint_states.name} for {self._ticks_js} ticks"
        if p.camera is not None:
            if self._ticks_image >= s.camera_stale_ticks:
                return f"no image on {p.camera.image.name} for {self._ticks_image} ticks"
            if self._image_error is not None:
                return f"{p.camera.image.name}: {self._image_error}"
        return None

    def command(self, q_target: np.ndarray) -> np.ndarray:
        if self.read_only or self.fault is not None:
            with self._lock:
                return self._q.copy()  # nothing sent: the robot stays where it is measured
        q_target = np.asarray(q_target, dtype=float)
        for g, idx, names in self._groups:
            msg = JointTrajectory(Header(0.0), names, (JointTrajectoryPoint(tuple(q_target[idx].tolist()), self.dt),))
            if self.transport.publish(g.topic, msg):
                self.published += 1
        return q_target.copy()

    def hold(self) -> None:
        with self._lock:
            q = self._q.copy()
        self.command(q)

    def set_camera_active(self, active: bool) -> None:
        self._camera_active = active  # frames still arrive and count; only decoding stops

    def camera_intrinsics(self, width: int, height: int) -> np.ndarray | None:
        """K from the robot's CameraInfo at an image size, None until one arrived."""
        with self._lock:
            info = self.info
        try:
            return images.intrinsics(info, width, height) if info is not None else None
        except ValueError:
            return None

    def close(self) -> None:
        self.transport.close()
