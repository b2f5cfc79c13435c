"""Simulator only: the foot, footrest and sock in the 3D view, and the Scene panel to change them.

Each analytic shape of the sim (console/sim/shapes.py) is a unit mesh posed by its frame and scaled
per axis, so updating the sock as it slides on costs three small property messages per shape.
Scene changes go to the loop as a ``ResetScene`` intent: only the control thread touches the robot.
"""

from __future__ import annotations

import numpy as np
import trimesh
import viser

from console.control import intents as I
from console.control.snapshot import Snapshot
from console.errors import UserError
from console.robot.transforms import wxyz_from_matrix
from console.sim.scene import BACKGROUNDS, SKIN_TONES, SceneCondition
from console.ui.context import UiContext


def _unit_mesh(kind: str) -> trimesh.Trimesh:
    if kind.startswith("ellipsoid"):
        return trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    if kind in ("cylinder", "tube"):
        return trimesh.creation.cylinder(radius=1.0, height=2.0, sections=24)
    return trimesh.creation.box(extents=(2.0, 2.0, 2.0))


class SceneView3D:
    """One client's 3D nodes for the sim scene; ``update`` is called by the render thread."""

    def __init__(self, target, view_source):
        self.target = target
        self.view_source = view_source  # () -> console.sim.robot.SceneView | None
        self._nodes: dict[str, tuple[viser.MeshHandle, tuple]] = {}
        self._poses: dict[str, tuple[bytes, tuple[float, ...]]] = {}  # last pose and size sent, per node
        self.label = target.scene.add_label("/scene/label", "", position=(0.55, -0.25, 0.75))

    def _shape(self, name: str, shape, opacity: float | None = None) -> None:
        key = (shape.kind, shape.rgb, opacity)
        node = self._nodes.get(name)
        if node is None or node[1] != key:
            if node is not None:
                node[0].remove()
            mesh = _unit_mesh(shape.kind)
            handle = self.target.scene.add_mesh_simple(
                f"/scene/{name}", mesh.vertices, mesh.faces, color=tuple(int(c * 255) for c in shape.rgb),
                opacity=opacity, side="double" if shape.kind in ("tube", "ellipsoid_open") else "front",
                cast_shadow=False, receive_shadow=False)
            self._nodes[name] = node = (handle, key)
            self._poses.pop(name, None)  # a new node starts at the origin
        handle = node[0]
        T = shape.T_world_shape
        pose = (np.asarray(T, np.float64).tobytes(), tuple(float(s) for s in shape.size))
        if self._poses.get(name) != pose:  # most of the scene stands still between frames
            self._poses[name] = pose
            handle.wxyz = wxyz_from_matrix(T)
            handle.position = T[:3, 3]
            handle.scale = pose[1]
        if not handle.visible:
            handle.visible = True

    def update(self, view) -> None:
        if view is None:
            return
        seen = set()
        for i, shape in enumerate(view.foot):
            self._shape(f"foot_{i}", shape)
            seen.add(f"foot_{i}")
        self._shape("footrest", view.footrest)
        seen.add("footrest")
        for i, shape in enumerate(view.sock):
            self._shape(f"sock_{i}", shape, opacity=0.85)
            seen.add(f"sock_{i}")
        for name, (handle, _) in self._nodes.items():
            if name not in seen and handle.visible:
                handle.visible = False
        text = f"{view.phase.name.lower().replace('_', ' ')} · {view.covered_fraction * 100:.0f} %"
        if view.failure:
            text += f" · {view.failure}"
        if self.label.text != text:
            self.label.text = text


class ScenePanel:
    """Per client: the condition of the simulated participant's foot, and reset."""

    def __init__(self, ctx: UiContext, client: viser.ClientHandle):
        self.ctx = ctx
        g = client.gui
        self.length = g.add_slider("Foot length (cm)", 15.0, 32.0, 0.5, 19.0, marks=(19, 23, 25, 27))
        self.angle = g.add_slider("Foot angle (deg)", 0.0, 80.0, 1.0, 40.0, marks=(30, 40, 50))
        self.skin = g.add_dropdown("Skin tone", tuple(SKIN_TONES), initial_value="mannequin"
                                   if "mannequin" in SKIN_TONES else next(iter(SKIN_TONES)))
        self.background = g.add_dropdown("Background", tuple(BACKGROUNDS), initial_value="known")
        self.stiffness = g.add_number("Ankle stiffness (Nm/rad)", 40.0, min=5.0, max=1000.0, step=5.0)
        self.apply = g.add_button("Apply and reset scene", icon="refresh",
                                  hint="a fresh sock in the hands; the robot returns to dressing_home")
        self.state = g.add_markdown("")
        self._text = ""

        @self.apply.on_click
        def _(event: viser.GuiEvent) -> None:
            try:
                condition = SceneCondition(foot_length_cm=float(self.length.value),
                                           foot_angle_deg=float(self.angle.value), skin_tone=self.skin.value,
                                           background=self.background.value,
                                           ankle_stiffness=float(self.stiffness.value))
            except UserError as err:
                ctx.notify(event.client, "Scene not changed", str(err), "red")
                return
            ctx.post(event.client, I.ResetScene(event.client_id, condition))

        self._actuation = [self.apply]

    def set_role(self, controlling: bool) -> None:
        for w in self._actuation:
            w.disabled = not controlling

    def update(self, snap: Snapshot) -> None:
        phase = snap.phase.name.lower().replace("_", " ") if snap.phase is not None else "-"
        text = f"phase: **{phase}**"
        if text != self._text:
            self.state.content = self._text = text
