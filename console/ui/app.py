"""The viser operator console: theme, access gate, per-client scene and panels, the render thread.

Everything a browser sees is built for that client in ``on_client_connect`` (``client.scene``,
``client.gui``): a shared widget broadcasts its new value to all browsers before any server-side
check could refuse it (notes/viser.md §6), and a browser that has not entered the passcode must
see nothing at all. One render thread reads the latest snapshot and updates every admitted
client; no UI code touches the robot.
"""

from __future__ import annotations

import base64
import queue
import threading
import time
from pathlib import Path

import numpy as np
import viser
from viser.theme import TitlebarConfig, TitlebarImage

from console.control import intents as I
from console.control.snapshot import Mode, Snapshot
from console.errors import UserError
from console.threads import lower_priority
from console.ui.access import AccessGuard
from console.ui.camera import CameraView, PromptPanel, compose_for
from console.ui.context import UiContext
from console.ui.gamepad_bridge import GamepadBridge
from console.ui.record import RecordPanel
from console.ui.robot_view import RobotView
from console.ui.run import RunPanel
from console.ui.scene import ScenePanel, SceneView3D
from console.ui.services import ConsoleServices
from console.ui.status import StatusStrip
from console.ui.system import SystemPanel
from console.ui.teleop import TeleopPanel
from console.ui.trials import TrialsPanel

WEBASSETS = Path(__file__).resolve().parents[2] / "webassets"
BRAND = (110, 168, 255)


class ClientScene:
    """One browser's 3D view: the live robot, camera, sim scene, keypoints and hand targets."""

    def __init__(self, ui: ConsoleUI, client: viser.ClientHandle):
        services = ui.services
        self.robot = RobotView(client, services.model)
        self.camera = CameraView(ui.ctx, client, services.model, ui.image_size)
        self.camera.on_pixel = ui.on_pixel
        self.scene = SceneView3D(client, None) if services.has_scene else None
        empty = (np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint8))
        self.keypoints = client.scene.add_point_cloud("/keypoints", *empty, point_size=0.012, point_shape="circle")
        self.hand_targets = client.scene.add_point_cloud("/hand_targets", *empty, point_size=0.015)

    def update(self, snap: Snapshot, T_world_camera: np.ndarray, scene_view, keypoints, plane_image) -> None:
        self.robot.update(snap.q)
        self.camera.set_camera_pose(T_world_camera)
        if self.scene is not None:
            self.scene.update(scene_view)
        _set_points(self.keypoints, keypoints)
        targets = None
        if snap.hand_targets is not None:
            targets = (snap.hand_targets, np.array([[255, 210, 0]] * 2, np.uint8))
        _set_points(self.hand_targets, targets)
        if plane_image is not None:
            self.camera.plane.image = plane_image


def _set_points(cloud, points_colors) -> None:
    if points_colors is None:
        if len(cloud.points):
            cloud.points = np.zeros((0, 3), np.float32)
            cloud.colors = np.zeros((0, 3), np.uint8)
        return
    points, colors = points_colors
    cloud.points = np.asarray(points, np.float32)
    cloud.colors = np.asarray(colors, np.uint8)


class ClientConsole:
    """Everything one admitted browser sees: its scene and its side panel."""

    def __init__(self, ui: ConsoleUI, client: viser.ClientHandle):
        self.client = client
        ctx, services = ui.ctx, ui.services
        self.scene = ClientScene(ui, client)
        self.status = StatusStrip(ctx, client)
        self.panels: dict[str, object] = {}
        tabs = client.gui.add_tab_group()
        with tabs.add_tab("Prompt", icon="pointer"):
            self.prompt = PromptPanel(ctx, client, self.scene.camera)
        with tabs.add_tab("Teleop", icon="arrows-move"):
            self.teleop = TeleopPanel(ctx, client, services.config.teleop.step_choices_m,
                                      services.config.teleop.step_m)
            self.gamepad = GamepadBridge(ctx, client, self.teleop)
        with tabs.add_tab("Record", icon="player-record"):
            self.panels["Record"] = RecordPanel(ctx, client)
        with tabs.add_tab("Run", icon="robot"):
            self.panels["Run"] = RunPanel(ctx, client)
        with tabs.add_tab("Trials", icon="clipboard-list"):
            self.panels["Trials"] = TrialsPanel(ctx, client)
        if services.has_scene:
            with tabs.add_tab("Scene", icon="shoe"):
                self.panels["Scene"] = ScenePanel(ctx, client)
        with tabs.add_tab("System", icon="settings"):
            self.system = SystemPanel(ctx, client, services.facts(), WEBASSETS / "help.html")
        self._controlling: bool | None = None

    def all_panels(self):
        return [self.prompt, self.teleop, self.gamepad, *self.panels.values(), self.system]

    def update(self, snap: Snapshot, image: np.ndarray | None) -> None:
        controlling = snap.controller_id == self.client.client_id
        if controlling != self._controlling:
            self._controlling = controlling
            for panel in self.all_panels():
                panel.set_role(controlling)
        self.status.update(snap)
        self.prompt.update(snap, image)
        self.teleop.update(snap)
        for panel in self.panels.values():
            panel.update(snap)
        self.system.update(snap)


class ConsoleUI:
    def __init__(self, server: viser.ViserServer, services: ConsoleServices, image_size: tuple[int, int]):
        self.server = server
        self.services = services
        self.image_size = image_size  # (H, W) of the camera
        cfg = services.config.ui
        # Admission first: from here on, nothing a browser sends is dispatched before it is admitted.
        self.access = AccessGuard(server, services.passcode)
        self.access.install()
        self.ctx = UiContext(server, services.loop, services.roles, services, admitted=self.access.is_admitted,
                             access=self.access, study_observers=bool(getattr(services, "study_observers", False)))
        self._configure_theme(cfg.environment_map)
        self.gate = self.access if self.access.gated else None  # None: everyone is admitted (local console)
        self.clients: dict[int, ClientConsole] = {}
        self._departed: set[int] = set()
        self._clients_lock = threading.Lock()
        self._admitted = threading.Condition(self._clients_lock)  # notified when a console joins ``clients``
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)
        server.initial_camera.position = (1.6, -1.6, 1.45)
        server.initial_camera.look_at = (0.4, 0.0, 0.65)
        self._halt = threading.Event()
        self._plane_period = 1.0 / cfg.camera_plane_hz
        self._period = 1.0 / cfg.publish_hz
        self._thread = threading.Thread(target=self._render_loop, name="ui-render", daemon=True)
        self._thread.start()

    # ---- setup --------------------------------------------------------------------------------

    def _configure_theme(self, environment_map: bool) -> None:
        logo = "data:image/svg+xml;base64," + base64.b64encode((WEBASSETS / "logo.svg").read_bytes()).decode()
        self.server.gui.configure_theme(
            titlebar_content=TitlebarConfig(buttons=(), image=TitlebarImage(
                image_url_light=logo, image_url_dark=logo, image_alt="Dressing Console", href=None)),
            control_width="large", dark_mode=True, show_logo=False, show_share_button=False, brand_color=BRAND)
        scene = self.server.scene
        if not environment_map:
            scene.configure_environment_map(None)
        scene.configure_default_lights(cast_shadow=False)
        scene.add_grid("/floor", width=3.0, height=3.0, cell_size=0.1, position=(0.4, 0.0, 0.0))

    def _connect(self, client: viser.ClientHandle) -> None:
        if self.gate is not None:
            self.gate.ask(client, on_admit=self._admit)
        else:
            self._admit(client)

    def _admit(self, client: viser.ClientHandle) -> None:
        became = self.ctx.roles.connect(client.client_id)
        if not self.access.is_admitted(client.client_id):  # it left between the passcode and here
            self.ctx.roles.disconnect(client.client_id)
            return
        console = ClientConsole(self, client)  # takes a while: the browser may leave meanwhile
        with self._clients_lock:
            if client.client_id in self._departed:
                self._departed.discard(client.client_id)
                return
            self.clients[client.client_id] = console
            self._admitted.notify_all()
        source = f" from {self.access.address(client.client_id)}" if self.gate is not None else ""
        self.ctx.write_log(f"client {client.client_id} connected{source} ({'controller' if became else 'observer'})")

    def wait_console(self, client_id: int, timeout: float) -> ClientConsole | None:
        """The client's console once it is fully built and admitted (None after ``timeout`` s)."""
        with self._admitted:
            self._admitted.wait_for(lambda: client_id in self.clients, timeout)
            return self.clients.get(client_id)

    def _disconnect(self, client: viser.ClientHandle) -> None:
        if not self.access.forget(client.client_id):
            return  # never admitted: counted by the access guard (System panel), not logged line by line
        with self._clients_lock:
            if self.clients.pop(client.client_id, None) is None and client.client_id in self.ctx.roles:
                self._departed.add(client.client_id)  # admitted, its console still being built
        was_controller = self.ctx.roles.controller == client.client_id
        new = self.ctx.roles.disconnect(client.client_id)
        self.ctx.write_log(f"client {client.client_id} left")
        snap = self.ctx.latest()
        if was_controller and snap is not None and (snap.mode in (Mode.TELEOP, Mode.HOMING) or snap.recording.active):
            # Watchdog: nobody is watching the teleoperated robot any more.
            self.ctx.loop.post(I.Stop(None, "controlling browser disconnected"))
            if snap.recording.active:
                self.ctx.loop.post(I.StopRecording(None))
        if new is not None:
            self.ctx.notify_all("Control handed over", f"client {new} now controls")

    def on_pixel(self, client, client_id: int | None, u: float, v: float, positive: bool) -> None:
        """A click on the camera image: a prompt point for the client's selected object."""
        if not self.ctx.controls(client_id):
            self.ctx.notify(client, "Not allowed", "you are observing: request control first", "red")
            return
        console = self.clients.get(client_id)
        obj = console.prompt.obj.value if console is not None else "sock"
        if console is not None and console.panels["Record"].segment.click(obj, u, v, positive, self.image_size):
            return  # a recording's first frame is shown for clicks (Record > Segment a recording)
        prompts = self.services.current_prompts()
        self.services.set_prompts(client, client_id, prompts.add(obj, u, v, positive))

    # ---- render -------------------------------------------------------------------------------

    def _render_loop(self) -> None:
        lower_priority()
        last_tick, last_plane = -1, 0.0
        while not self._halt.is_set():
            snap = self.ctx.loop.bus.wait_newer(last_tick, timeout=0.5)
            if snap is None or snap.tick == last_tick:
                continue
            last_tick = snap.tick
            start = time.perf_counter()
            plane = time.monotonic() - last_plane >= self._plane_period
            if plane:
                last_plane = time.monotonic()
            try:
                self._render(snap, plane)
            except Exception as err:  # never let a rendering bug kill the thread
                self.ctx.write_log(f"render error: {type(err).__name__}: {err}")
            self._halt.wait(max(0.0, self._period - (time.perf_counter() - start)))

    def _collect_recordings(self) -> None:
        """Finished recordings go to the study log (demo index, trial outcome forms)."""
        while True:
            try:
                result = self.ctx.loop.finished_recordings.get_nowait()
            except queue.Empty:
                return
            try:
                self.services.study.recording_finished(result)
            except UserError as err:
                self.ctx.write_log(f"study log: {err}")

    def _render(self, snap: Snapshot, plane: bool) -> None:
        self._collect_recordings()
        services = self.services
        T_world_camera = services.model.camera_pose(snap.q)
        scene_view = services.scene_view() if services.has_scene else None
        keypoints = self._keypoints(snap)
        with self._clients_lock:
            consoles = list(self.clients.values())
        images: dict = {}
        for console in consoles:
            options = console.prompt.options()
            if options not in images:
                images[options] = compose_for(options, snap)
            image = images[options]
            draft = console.panels["Record"].segment.plane_image()  # a recording's first frame to click on
            plane_image = image if draft is None else draft
            console.scene.update(snap, T_world_camera, scene_view, keypoints, plane_image if plane else None)
            console.update(snap, image)

    def _keypoints(self, snap: Snapshot):
        points = self.services.keypoints_3d(snap)
        if points is None:
            return None
        now, nxt = points
        colors = np.concatenate([np.tile([[40, 120, 255]], (len(now), 1)), np.tile([[255, 40, 40]], (len(nxt), 1))])
        return np.concatenate([now, nxt]), colors

    def stop(self) -> None:
        self._halt.set()
        self._thread.join(2.0)
