"""The camera: a clickable image plane in the 3D view, a live thumbnail, and the Prompt panel.

The plane hangs in the head camera's optical frame at ``PLANE_DEPTH`` and exactly covers the
camera's field of view, so the image sits where the camera sees it. "Look through camera" puts the
viewer at the camera with its vertical field of view: the plane then fills the view and a click
lands on the pixel under the cursor. Ray -> pixel is ``pixel_from_ray`` (notes/viser.md §3).
"""

from __future__ import annotations

import threading

import numpy as np
import viser

from console.control.snapshot import Snapshot
from console.errors import UserError
from console.perception.prompts import PromptSet
from console.robot.state import OBJECTS
from console.robot.transforms import wxyz_from_matrix
from console.ui.context import UiContext
from console.ui.overlay import OverlayOptions, compose

PLANE_DEPTH = 0.30  # m in front of the camera


def pixel_from_ray(origin, direction, T_world_plane: np.ndarray, plane_size: tuple[float, float],
                   image_size: tuple[int, int]) -> tuple[float, float] | None:
    """Where a viewer ray hits the image plane, in pixels (u right, v down), or None on a miss."""
    o, d = np.asarray(origin, float), np.asarray(direction, float)
    R, t = T_world_plane[:3, :3], T_world_plane[:3, 3]
    n = R[:, 2]
    denom = float(d @ n)
    if abs(denom) < 1e-9:
        return None
    s = float((t - o) @ n) / denom
    if s <= 0:
        return None
    p = R.T @ (o + s * d - t)
    (rw, rh), (h, w) = plane_size, image_size
    u, v = (p[0] / rw + 0.5) * w, (p[1] / rh + 0.5) * h
    if not (0 <= u < w and 0 <= v < h):
        return None
    return u, v


class CameraView:
    """One client's 3D camera parts: camera frame, frustum, clickable image plane."""

    def __init__(self, ctx: UiContext, target, model, image_size: tuple[int, int]):
        self.ctx, self.model = ctx, model
        self.image_size = image_size  # (H, W)
        h, w = image_size
        K = model.camera_intrinsics(w, h)
        self.fy = K[1, 1]
        self.vfov = 2 * np.arctan(h / (2 * K[1, 1]))
        self.plane_size = (PLANE_DEPTH * w / K[0, 0], PLANE_DEPTH * h / K[1, 1])
        scene = target.scene
        self.frame = scene.add_frame("/camera", show_axes=False)
        scene.add_camera_frustum("/camera/frustum", fov=float(self.vfov), aspect=w / h, scale=0.08,
                                 color=(110, 168, 255))
        self.plane = scene.add_image("/camera/image", np.zeros((h, w, 3), np.uint8), self.plane_size[0],
                                     self.plane_size[1], format="jpeg", jpeg_quality=80,
                                     position=(0.0, 0.0, PLANE_DEPTH), cast_shadow=False, receive_shadow=False)
        self.T_world_camera = np.eye(4)
        self._lock = threading.Lock()
        self.plane.on_click(self._clicker(True))
        self.plane.on_click(modifier="shift")(self._clicker(False))
        self.on_pixel = None  # set by the app: (client, u, v, positive) -> None

    def T_world_plane(self) -> np.ndarray:
        T = np.eye(4)
        T[2, 3] = PLANE_DEPTH
        with self._lock:
            return self.T_world_camera @ T

    def set_camera_pose(self, T_world_camera: np.ndarray) -> None:
        with self._lock:
            if np.allclose(T_world_camera, self.T_world_camera, atol=1e-5):
                return
            self.T_world_camera = T_world_camera.copy()
        self.frame.wxyz = wxyz_from_matrix(T_world_camera)
        self.frame.position = T_world_camera[:3, 3]

    def _clicker(self, positive: bool):
        def on_click(event: viser.SceneNodePointerEvent) -> None:
            hit = pixel_from_ray(event.ray_origin, event.ray_direction, self.T_world_plane(), self.plane_size,
                                 self.image_size)
            if hit is None:
                self.ctx.notify(event.client, "Missed the image", "click inside the camera image", "yellow")
                return
            if self.on_pixel is not None:
                self.on_pixel(event.client, event.client_id, hit[0], hit[1], positive)
        return on_click

    def look_through(self, client: viser.ClientHandle) -> None:
        """Put the client's viewer at the head camera so the image plane fills its view."""
        T = self.T_world_plane()
        with self._lock:
            cam = self.T_world_camera.copy()
        client.camera.fov = float(self.vfov)
        client.camera.position = cam[:3, 3]
        client.camera.look_at = T[:3, 3]
        client.camera.up_direction = -cam[:3, 1]


class PromptPanel:
    """Per client: object selector, undo/clear, overlay toggles, the live thumbnail."""

    def __init__(self, ctx: UiContext, client: viser.ClientHandle, camera: CameraView):
        self.ctx, self.client, self.camera = ctx, client, camera
        g = client.gui
        h, w = camera.image_size
        self.thumb = g.add_image(np.zeros((h, w, 3), np.uint8), label="camera", format="jpeg", jpeg_quality=75)
        self.obj = g.add_button_group("Object", OBJECTS)
        self.obj.value = OBJECTS[0]
        self.look = g.add_button("Look through camera", icon="camera",
                                 hint="fill the 3D view with the camera image; click = +, shift-click = −")
        self.look.on_click(lambda e: camera.look_through(e.client))
        self.undo = g.add_button("Undo last click", icon="arrow-back-up")
        self.clear = g.add_button("Clear object", icon="trash")
        self.show_masks = g.add_checkbox("Masks", True)
        self.show_depth = g.add_checkbox("Depth colormap", False)
        self.show_masked = g.add_checkbox("Masked depth", False)
        self.show_rgb = g.add_checkbox("RGB", True)
        self.info = g.add_markdown("")
        self.undo.on_click(lambda e: self._edit(e, lambda p: p.undo(self.obj.value)))
        self.clear.on_click(lambda e: self._edit(e, lambda p: p.clear(self.obj.value)))
        for i, obj in enumerate(OBJECTS):
            g.add_command(f"Prompt {obj}", hotkey=str(i + 1), description=f"select {obj} for clicks").on_trigger(
                lambda e, obj=obj: setattr(self.obj, "value", obj))
        self._actuation = [self.undo, self.clear]
        self._info = ""

    def options(self) -> OverlayOptions:
        return OverlayOptions(rgb=self.show_rgb.value, masks=OBJECTS if self.show_masks.value else (),
                              depth=self.show_depth.value, masked_depth=self.show_masked.value)

    def _edit(self, event, change) -> None:
        current = self.ctx.services.current_prompts()
        try:
            self.ctx.services.set_prompts(event.client, event.client_id, change(current))
        except UserError as err:
            self.ctx.notify(event.client, "Prompt not changed", str(err), "red")

    def set_role(self, controlling: bool) -> None:
        for w in self._actuation:
            w.disabled = not controlling

    def update(self, snap: Snapshot, image: np.ndarray | None) -> None:
        if image is not None:
            self.thumb.image = image
        counts = ", ".join(f"{obj}: {sum(1 for p in snap.prompts.get(obj, []) if p[2])}+ "
                           f"{sum(1 for p in snap.prompts.get(obj, []) if not p[2])}−" for obj in OBJECTS)
        text = f"clicks — {counts}  \nperception {snap.perception.latency_ms:.1f} ms" + (
            f"  \n**perception error:** {snap.perception.error}" if snap.perception.error else "")
        if text != self._info:
            self.info.content = self._info = text


def empty_prompts(image_size: tuple[int, int]) -> PromptSet:
    return PromptSet(image_size)


def compose_for(panel_options: OverlayOptions, snap: Snapshot) -> np.ndarray | None:
    p = snap.perception
    if p.rgb is None:
        return None
    return compose(p.rgb, p.masks, p.depth, snap.prompts, snap.autonomy.keypoints_now,
                   snap.autonomy.keypoints_next, panel_options)
