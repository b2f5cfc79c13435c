"""The viser operator console: theme, shared 3D scene, per-client panels, and the render thread.

Shared scene nodes (robot, camera, foot, keypoints) are drawn once for everyone. Every widget is
built per client in ``on_client_connect``, because a shared widget broadcasts its new value to all
browsers before any server-side check could refuse it (notes/viser.md §6). One render thread reads
the latest snapshot and updates everything; no UI code ever touches the robot.
"""

from __future__ import annotations

import base64
import threading
import time
from pathlib import Path

import numpy as np
import viser
from viser.theme import TitlebarButton, TitlebarConfig, TitlebarImage

from console.control import intents as I
from console.control.snapshot import Mode, Snapshot
from console.ui.camera import CameraView, PromptPanel, compose_for
from console.ui.context import UiContext
from console.ui.robot_view import RobotView
from console.ui.run import RunPanel
from console.ui.scene import ScenePanel, SceneView3D
from console.ui.status import StatusStrip
from console.ui.system import SystemPanel
from console.ui.teleop import TeleopPanel

WEBASSETS = Path(__file__).resolve().parents[2] / "webassets"
BRAND = (110, 168, 255)


class ClientConsole:
    """Everything one browser sees in its side panel."""

    def __init__(self, ui: ConsoleUI, client: viser.ClientHandle):
        self.client = client
        ctx, services = ui.ctx, ui.ctx.services
        self.status = StatusStrip(ctx, client)
        self.panels: dict[str, object] = {}
        tabs = client.gui.add_tab_group()
        with tabs.add_tab("Prompt", icon="pointer"):
            self.prompt = PromptPanel(ctx, client, ui.camera)
        with tabs.add_tab("Teleop", icon="arrows-move"):
            self.teleop = TeleopPanel(ctx, client, services.config.teleop.step_choices_m,
                                      services.config.teleop.step_m)
        with tabs.add_tab("Run", icon="robot"):
            self.panels["Run"] = RunPanel(ctx, client)
        if services.has_scene:
            with tabs.add_tab("Scene", icon="shoe"):
                self.panels["Scene"] = ScenePanel(ctx, client)
        with tabs.add_tab("System", icon="settings"):
            self.system = SystemPanel(ctx, client, services.facts())
        self._controlling: bool | None = None

    def all_panels(self):
        return [self.prompt, self.teleop, *self.panels.values(), self.system]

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
    def __init__(self, server: viser.ViserServer, services, image_size: tuple[int, int]):
        self.server = server
        self.services = services
        cfg = services.config.ui
        self.ctx = UiContext(server, services.loop, services.roles, services)
        self._configure_theme(cfg.environment_map)
        model = services.model
        self.robot = RobotView(server, model)
        self.camera = CameraView(self.ctx, model, image_size)
        self.camera.on_pixel = self._on_pixel
        self.keypoints = server.scene.add_point_cloud(
            "/keypoints", np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint8), point_size=0.012,
            point_shape="circle")
        self.hand_targets = server.scene.add_point_cloud(
            "/hand_targets", np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint8), point_size=0.015)
        self.scene_view = SceneView3D(server, services.scene_view) if services.has_scene else None
        self.clients: dict[int, ClientConsole] = {}
        self._clients_lock = threading.Lock()
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)
        server.initial_camera.position = (1.9, -1.3, 1.5)
        server.initial_camera.look_at = (0.45, 0.0, 0.7)
        self._halt = threading.Event()
        self._plane_period = 1.0 / cfg.camera_plane_hz
        self._period = 1.0 / cfg.publish_hz
        self._thread = threading.Thread(target=self._render_loop, name="ui-render", daemon=True)
        self._thread.start()

    # ---- setup --------------------------------------------------------------------------------

    def _configure_theme(self, environment_map: bool) -> None:
        logo = "data:image/svg+xml;base64," + base64.b64encode((WEBASSETS / "logo.svg").read_bytes()).decode()
        help_href = "https://localhost/help"  # replaced below when the help page is served
        buttons = ()
        help_page = WEBASSETS / "help.html"
        if help_page.exists():
            help_href = "data:text/html;base64," + base64.b64encode(help_page.read_bytes()).decode()
            buttons = (TitlebarButton(text="Operator help", icon="Description", href=help_href),)
        self.server.gui.configure_theme(
            titlebar_content=TitlebarConfig(buttons=buttons, image=TitlebarImage(
                image_url_light=logo, image_url_dark=logo, image_alt="Dressing Console", href=None)),
            control_layout="fixed", control_width="large", dark_mode=True, show_logo=False,
            show_share_button=False, brand_color=BRAND)
        scene = self.server.scene
        if not environment_map:
            scene.configure_environment_map(None)
        scene.configure_default_lights(cast_shadow=False)
        scene.add_grid("/floor", width=3.0, height=3.0, cell_size=0.1, position=(0.4, 0.0, 0.0))

    def _connect(self, client: viser.ClientHandle) -> None:
        became = self.ctx.roles.connect(client.client_id)
        console = ClientConsole(self, client)
        with self._clients_lock:
            self.clients[client.client_id] = console
        self.ctx.write_log(f"client {client.client_id} connected ({'controller' if became else 'observer'})")

    def _disconnect(self, client: viser.ClientHandle) -> None:
        was_controller = self.ctx.roles.controller == client.client_id
        with self._clients_lock:
            self.clients.pop(client.client_id, None)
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

    def _on_pixel(self, client, client_id: int | None, u: float, v: float, positive: bool) -> None:
        if not self.ctx.controls(client_id):
            self.ctx.notify(client, "Not allowed", "you are observing: request control first", "red")
            return
        console = self.clients.get(client_id)
        obj = console.prompt.obj.value if console is not None else "sock"
        prompts = self.services.current_prompts()
        self.services.set_prompts(client, client_id, prompts.add(obj, u, v, positive))

    # ---- render -------------------------------------------------------------------------------

    def _render_loop(self) -> None:
        last_tick, last_plane = -1, 0.0
        while not self._halt.is_set():
            snap = self.ctx.loop.bus.wait_newer(last_tick, timeout=0.5)
            if snap is None or snap.tick == last_tick:
                continue
            last_tick = snap.tick
            start = time.perf_counter()
            try:
                self._render(snap, plane=time.monotonic() - last_plane >= self._plane_period)
            except Exception as err:  # never let a rendering bug kill the thread
                self.ctx.write_log(f"render error: {type(err).__name__}: {err}")
            if time.monotonic() - last_plane >= self._plane_period:
                last_plane = time.monotonic()
            self._halt.wait(max(0.0, self._period - (time.perf_counter() - start)))

    def _render(self, snap: Snapshot, plane: bool) -> None:
        model = self.services.model
        self.robot.update(snap.q)
        self.camera.set_camera_pose(model.camera_pose(snap.q))
        if self.scene_view is not None:
            self.scene_view.update(snap)
        self._draw_keypoints(snap)
        if snap.hand_targets is not None:
            self.hand_targets.points = snap.hand_targets.astype(np.float32)
            self.hand_targets.colors = np.array([[255, 210, 0]] * 2, np.uint8)
        elif len(self.hand_targets.points):
            self.hand_targets.points = np.zeros((0, 3), np.float32)
            self.hand_targets.colors = np.zeros((0, 3), np.uint8)
        with self._clients_lock:
            consoles = list(self.clients.values())
        images: dict = {}
        for console in consoles:
            options = console.prompt.options()
            if options not in images:
                images[options] = compose_for(options, snap)
            console.update(snap, images[options])
        if plane and consoles:
            controller = self.clients.get(snap.controller_id) or consoles[0]
            image = images.get(controller.prompt.options())
            if image is not None:
                self.camera.plane.image = image

    def _draw_keypoints(self, snap: Snapshot) -> None:
        points = self.services.keypoints_3d(snap)
        if points is None:
            if len(self.keypoints.points):
                self.keypoints.points = np.zeros((0, 3), np.float32)
                self.keypoints.colors = np.zeros((0, 3), np.uint8)
            return
        now, nxt = points
        self.keypoints.points = np.concatenate([now, nxt]).astype(np.float32)
        self.keypoints.colors = np.concatenate([
            np.tile([[40, 120, 255]], (len(now), 1)), np.tile([[255, 40, 40]], (len(nxt), 1))]).astype(np.uint8)

    def stop(self) -> None:
        self._halt.set()
        self._thread.join(2.0)
