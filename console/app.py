"""``dressing-console serve``: choose the backends, wire loop and UI, serve until Ctrl-C.

This is the one place that knows which robot, segmenter, depth and policy backends exist. The
``ConsoleApp`` factory is also what the integration and browser tests start (port 0, no
environment map), so they exercise exactly the code users run.
"""

from __future__ import annotations

import ipaddress
import os
import socket
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from console.config import ConsoleConfig, load_config
from console.control import intents as I
from console.control.loop import ControlLoop
from console.control.recorder import Recorder
from console.control.roles import Roles
from console.control.safety import SafetySupervisor
from console.errors import UserError
from console.perception.pipeline import PerceptionPipeline
from console.perception.prompts import PromptSet
from console.perception.worker import PerceptionWorker
from console.robot.ik import DualArmIK
from console.robot.model import RobotModel
from console.robot.teleop import TeleopMapper
from console.threads import lower_priority
from console.trials.study import StudyContext


@dataclass(frozen=True)
class AppOptions:
    """Everything ``serve`` can be told; the CLI fills it from its arguments."""

    host: str = "127.0.0.1"
    port: int = 8080
    urdf: str | None = None
    robot: str = "sim"
    data: Path = Path("sessions")
    policy: str | None = "shipped"
    segmenter: str = "builtin"
    depth: str = "sim"
    sam2_model: str = "facebook/sam2.1-hiera-tiny"
    dam_model: str = "depth-anything/Depth-Anything-V2-Small-hf"
    camera: str | None = None
    ros_transport: str = "rosbridge"  # --robot ros: rosbridge (ROS 1/2 via rosbridge_server) or dds (ROS 2)
    ros_url: str | None = None  # ws://HOST:9090 (rosbridge) or dds://DOMAIN; None: the transport's default
    robot_profile: str = "torobo"  # a shipped profile's name or a TOML file
    read_only: bool = False  # --robot ros: connect, show and record, never publish a command
    passcode: str | None = None
    study_observers: bool = False  # observers may also download the report and read participant details
    config: ConsoleConfig = field(default_factory=ConsoleConfig)
    environment_map: bool = True
    start_loop: bool = True


def is_local(host: str) -> bool:
    if host in ("localhost", ""):
        return host == "localhost"
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_port_free(host: str, port: int) -> None:
    if port == 0:
        return
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, port))
        except OSError as err:
            raise UserError(f"port {port} on {host} is not available ({err.strerror}); choose another with --port") from None


def build_robot(options: AppOptions, model: RobotModel, camera_size: tuple[int, int]):
    if options.robot == "ros":
        return build_ros_robot(options, model, camera_size[0])
    if options.robot != "sim":
        raise UserError(f"unknown robot backend {options.robot!r} (choose sim or ros)")
    if options.read_only:
        raise UserError("--read-only is for the real robot (--robot ros)")
    from console.sim.robot import SimRobot
    from console.sim.scene import SceneCondition
    from console.sim.world import DressingWorld

    world = DressingWorld(model, SceneCondition(), seed=0)
    return SimRobot(model, world=world, camera_size=camera_size, realtime=True, camera_process=True)


def build_ros_robot(options: AppOptions, model: RobotModel, camera_width: int):
    """The ROS robot by its profile over the chosen transport, connected (bounded) or a UserError."""
    if options.depth == "sim" or options.segmenter == "oracle":
        raise UserError("--robot ros needs --depth dam and a segmenter other than oracle: the sim's depth and "
                        "object ids exist only in the simulator")
    if options.camera is not None:
        raise UserError("--robot ros uses the robot's head camera (the profile's camera topic), not --camera")
    from console.robot.ros.profile import load_profile
    from console.robot.ros.robot import RosRobot
    from console.robot.ros.transport import make_transport

    profile = load_profile(options.robot_profile)
    transport = make_transport(options.ros_transport, options.ros_url)
    return RosRobot(model, profile, transport, read_only=options.read_only, camera_width=camera_width).connect()


def build_pipeline(options: AppOptions) -> PerceptionPipeline:
    from console.perception.depth import make_depth
    from console.perception.segmenter import make_segmenter

    seg_options = {"sam2": {"model": options.sam2_model}}.get(options.segmenter, {})
    depth_options = {"dam": {"model": options.dam_model}}.get(options.depth, {})
    return PerceptionPipeline(make_segmenter(options.segmenter, **seg_options),
                              make_depth(options.depth, **depth_options))


def load_runner(name: str):
    """A PolicyRunner for a checkpoint ('shipped' or a path); UserError when it cannot be loaded.

    The runner carries ``name`` (the file name) and ``sha256`` (hex digest of the file's bytes, computed
    once here): the study log records both for every trial it runs. ``lerobot:DIR`` (or ``console:CKPT``)
    is a policy in a worker process instead, answering within one tick or holding the run."""
    import hashlib

    if name.startswith(("lerobot:", "console:")):
        from console.baselines.client import worker_policy

        return worker_policy(name)

    from console.policy.checkpoint import load_checkpoint, resolve_checkpoint
    from console.policy.runner import PolicyRunner

    path = resolve_checkpoint(name)
    runner = PolicyRunner(load_checkpoint(path))
    runner.name = path.name
    try:
        runner.sha256 = hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as err:
        raise UserError(f"cannot read checkpoint {path}: {err.strerror}") from None
    return runner


def initial_policy(name: str | None):
    """The policy ``serve`` starts with, or None and the reason (a console without one still runs)."""
    if name is None:
        return None, "no policy selected"
    from console.policy.checkpoint import resolve_checkpoint

    if name == "shipped" and not resolve_checkpoint(name).exists():
        return None, "no shipped checkpoint in this build"
    runner = load_runner(name)
    return runner, f"policy {runner.name}"


def open_store(data_root: Path):
    """The study log; a console without a writable data root still runs (and says why)."""
    from console.trials.store import TrialStore

    try:
        data_root.mkdir(parents=True, exist_ok=True)
        return TrialStore(data_root / "console.sqlite"), f"study log {data_root / 'console.sqlite'}"
    except (UserError, OSError) as err:
        return None, f"study log unavailable: {err}"


def open_external_camera(options: AppOptions):
    """The OpenCV camera of ``--camera`` and its frame size (W, H), after its first frame arrived."""
    if options.depth == "sim" or options.segmenter == "oracle":
        raise UserError("--camera needs --depth dam and a segmenter other than oracle: the sim's depth and "
                        "object ids exist only for the simulated camera")
    from console.perception.camera import open_camera

    camera = open_camera(options.camera, loop=True)
    deadline = time.monotonic() + 5.0
    while (frame := camera.read_latest(max_age_ms=5000)) is None:
        if time.monotonic() > deadline:
            camera.close()
            raise UserError(f"camera {options.camera!r} delivered no frame within 5 s")
        time.sleep(0.05)
    h, w = frame.rgb.shape[:2]
    return camera, (w, h)


class ConsoleApp:
    """The running console: model, robot, loop, perception, policy, study store and the web UI."""

    def __init__(self, options: AppOptions):
        self.options = options
        self.config = options.config
        if not options.environment_map:
            self.config = replace(self.config, ui=replace(self.config.ui, environment_map=False))
        from console.ui.access import resolve_passcode

        passcode = options.passcode or os.environ.get("CONSOLE_PASSCODE")
        # when set, every browser must enter it (console/ui/access.py); beyond localhost there always is one
        self.passcode, self.passcode_generated = resolve_passcode(passcode, is_local(options.host))
        self.study_observers = options.study_observers
        check_port_free(options.host, options.port)
        self.data_root = Path(options.data)
        self.model = RobotModel.load(options.urdf)
        w = self.config.camera.width
        self.camera_size = (w, w * 3 // 4)
        self.robot = build_robot(options, self.model, self.camera_size)
        self.camera_size = getattr(self.robot, "camera_size", self.camera_size)  # a real camera's aspect
        try:
            self.pipeline = build_pipeline(options)
        except BaseException:
            self.robot.close()  # a connected robot must not outlive a console that failed to start
            raise
        policy, self.policy_note = initial_policy(options.policy)  # then the loop's: read ``loop.policy``
        self.roles = Roles()
        dt = 1.0 / self.config.loop.rate_hz
        self.safety = SafetySupervisor(self.model, self.config.safety, dt)
        self.teleop = TeleopMapper(self.model, DualArmIK(self.model))
        self.recorder = Recorder(self.data_root, list(self.model.joint_names))
        self.store, self.store_note = open_store(self.data_root)
        self.study = StudyContext(self.store, self.data_root)
        self.camera = None
        if options.camera is not None:
            self.camera, self.camera_size = open_external_camera(options)
        self.loop = ControlLoop(self.robot, self.model, self.safety, self.teleop, self.roles, self.recorder,
                                perception=PerceptionWorker(self.pipeline), policy=policy, camera=self.camera,
                                image_size=(self.camera_size[1], self.camera_size[0]), config=self.config.loop,
                                watched=lambda: self.ui is not None and bool(self.ui.clients))
        self._prompts = PromptSet((self.camera_size[1], self.camera_size[0]))
        self._prompts_lock = threading.Lock()
        self.server = None
        self.ui = None
        self.started = time.time()

    # ---- what panels may use --------------------------------------------------------------------

    def current_prompts(self) -> PromptSet:
        with self._prompts_lock:
            return self._prompts

    def set_prompts(self, client, client_id: int | None, prompts: PromptSet) -> bool:
        with self._prompts_lock:
            ok = self.ui.ctx.post(client, I.SetPrompts(client_id, prompts)) if self.ui else \
                self.loop.post(I.SetPrompts(client_id, prompts)).ok
            if ok:
                self._prompts = prompts
            return ok

    def recording_backends(self):
        """For segmenting a recording: the console's segmenter (builtin unless it runs sam2) and its depth
        backend when that is dam, else None (the recording's camera depth)."""
        from console.perception.imported import recording_backends

        segmenter = "sam2" if self.options.segmenter == "sam2" else "builtin"
        depth = "dam" if self.options.depth == "dam" else None
        return recording_backends(segmenter, depth, sam2_model=self.options.sam2_model,
                                  dam_model=self.options.dam_model)

    def facts(self) -> dict[str, str]:
        import viser

        import console

        return {
            "robot": f"{self.options.robot} ({self.model.urdf_path.name}, {self.model.n} joints)" + (
                f", {self.options.ros_transport} {self.robot.transport.url}, profile {self.robot.profile.name}"
                f"{', read-only' if self.options.read_only else ''}" if self.options.robot == "ros" else ""),
            "segmenter": self.options.segmenter, "depth": self.options.depth,
            "policy": self.policy_note,
            "camera": self.options.camera or f"sim head camera {self.camera_size[0]}x{self.camera_size[1]} px",
            "data folder": str(self.data_root.resolve()), "study log": self.store_note,
            "versions": f"console {console.__version__}, viser {viser.__version__}",
        }

    def load_policy(self, name: str):
        return load_runner(name)

    @property
    def has_scene(self) -> bool:
        return hasattr(self.robot, "scene_view")

    def scene_view(self):
        """The simulator's foot and sock for the 3D view (display only), or None."""
        view = getattr(self.robot, "scene_view", None)
        return view() if view is not None else None

    def trial_banner(self) -> str | None:
        return self.study.banner()

    def camera_intrinsics(self, width: int, height: int) -> np.ndarray:
        """The robot's own camera calibration (a ROS CameraInfo) when it has one, else the model's pinhole."""
        own = getattr(self.robot, "camera_intrinsics", None)
        K = own(width, height) if own is not None else None
        return K if K is not None else self.model.camera_intrinsics(width, height)

    def keypoints_3d(self, snap) -> tuple[np.ndarray, np.ndarray] | None:
        """Keypoints lifted into the world along their camera rays, at the metric depth of the pixel."""
        a, p = snap.autonomy, snap.perception
        if a.keypoints_now is None or p.depth_m is None:
            return None
        h, w = p.depth_m.shape
        K = self.camera_intrinsics(w, h)
        T = self.model.camera_pose(snap.q)

        def lift(kp: np.ndarray) -> np.ndarray:
            xy = kp.reshape(-1, 3)[:, :2] * [w - 1, h - 1]
            cols = np.clip(np.round(xy[:, 0]).astype(int), 0, w - 1)
            rows = np.clip(np.round(xy[:, 1]).astype(int), 0, h - 1)
            z = p.depth_m[rows, cols]
            keep = z > 0
            rays = np.stack([(xy[:, 0] - K[0, 2]) / K[0, 0], (xy[:, 1] - K[1, 2]) / K[1, 1], np.ones(len(xy))], 1)
            pts = rays[keep] * z[keep, None]
            return pts @ T[:3, :3].T + T[:3, 3]

        return lift(a.keypoints_now), lift(a.keypoints_next)

    # ---- lifecycle ------------------------------------------------------------------------------

    def serve(self, yield_to_control: bool = False) -> None:
        """Start the control loop and the web server.

        ``yield_to_control`` (the real ``serve`` process) starts the loop thread first and then lowers
        the priority of the calling thread, so every web-server thread created afterwards inherits a
        lower priority than the control loop: on a loaded laptop the loop still wakes on time.
        """
        import viser

        from console.ui.app import ConsoleUI

        if self.options.start_loop:
            self.loop.start()
        if yield_to_control:
            lower_priority(5)
        try:
            self.server = viser.ViserServer(host=self.options.host, port=self.options.port, verbose=False)
        except OSError as err:
            self.loop.stop()
            raise UserError(f"cannot serve on {self.options.host}:{self.options.port}: {err.strerror}") from None
        self.ui = ConsoleUI(self.server, self, (self.camera_size[1], self.camera_size[0]))

    @property
    def port(self) -> int:
        return self.server.get_port()

    def close(self) -> None:
        self.loop.stop()
        if self.ui is not None:
            self.ui.stop()
        if self.server is not None:
            self.server.stop()
        self.robot.close()
        if self.camera is not None:
            self.camera.close()
        if self.store is not None:
            self.store.close()


def options_from_args(args) -> AppOptions:
    return AppOptions(host=args.host, port=args.port, urdf=args.urdf, robot=args.robot, data=Path(args.data),
                      policy=args.policy, segmenter=args.segmenter, depth=args.depth, sam2_model=args.sam2_model,
                      dam_model=args.dam_model, camera=args.camera, passcode=args.passcode,
                      ros_transport=args.ros_transport, ros_url=args.ros_url, robot_profile=args.robot_profile,
                      read_only=args.read_only,
                      study_observers=bool(getattr(args, "study_observers", False)),
                      config=load_config(args.config))


def run_cli(args) -> int:
    app = ConsoleApp(options_from_args(args))
    app.serve(yield_to_control=True)
    print(f"Dressing console on http://{args.host}:{app.port}  ({app.policy_note}; Ctrl-C to quit)", flush=True)
    if app.passcode_generated:
        print(f"Passcode (generated for this run, every browser must enter it): {app.passcode}", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        print("stopping: robot holds", flush=True)
    finally:
        app.loop.post(I.Stop(None, "console shutting down"))
        time.sleep(0.1)
        app.close()
    return 0
