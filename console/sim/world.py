"""The dressing world: robot joints, foot and sock stepped together, deterministically, at 20 Hz.

``DressingWorld.step(q_target)`` is one control tick: the joints move toward the target (joints.py),
the thumb tips' positions in the foot frame advance the sock (sock.py), the sock's forces act back on
the thumbs (tactile), on the joints (tau = inverse dynamics - J^T F) and on the foot (it pitches about
the heel with the trial's ankle stiffness). Each episode is one trial: ``reset`` draws its
``TrialVariation`` from (condition, seed) unless given one (``NOMINAL``: the bare condition). The only
randomness is seeded, so the same (condition, seed, commands) give a byte-identical episode, images
included. Rendering is separate and optional.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from console.robot.state import ObjectId, Phase
from console.sim.joints import DT, JointServo
from console.sim.render import FootCover, Renderer, RenderResult, robot_shapes
from console.sim.scene import SOCK_RGB, FootModel, SceneCondition, footrest_shape
from console.sim.shapes import Shape, frame_from_axis
from console.sim.sock import (
    ARM_COLLISION_M,
    FORCE_LIMIT_N,
    MAX_ANKLE_DEFLECTION_RAD,
    PAPER_SOCK,
    TORQUE_LIMIT_FRACTION,
    SockModel,
    SockState,
)
from console.sim.variation import NOMINAL, TrialVariation, draw_variation, expose

ANKLE_LAG = 0.5  # fraction of the way to the static deflection per tick
COLLISION_LINKS = ("arm/link_4", "arm/link_5", "arm/link_6", "arm/link_7", "hand/base_link")


@dataclass(frozen=True)
class WorldStep:
    """The world after one tick. Joint vectors (n,) in RobotModel.joint_names order; world frame, SI."""

    tick: int
    t: float  # s, tick * DT (simulated time)
    q: np.ndarray  # rad
    dq: np.ndarray  # rad/s
    tau: np.ndarray  # Nm, inverse dynamics minus J^T of the sock forces
    q_target: np.ndarray  # rad, the clipped command of this tick
    tactile: np.ndarray  # (2,) N, |force| on the left and right thumb-tip FSR
    thumb_forces: np.ndarray  # (2, 3) N, force of the sock on each thumb tip, world axes
    thumbs: np.ndarray  # (2, 3) m, thumb-tip positions, world
    sock: SockState
    T_world_foot: np.ndarray  # (4, 4) the (deflected) foot frame
    arm_distance: float  # m, closest left-right arm/hand surfaces (negative: overlapping)

    @property
    def phase(self) -> Phase:
        return self.sock.phase


@dataclass(frozen=True)
class SceneFrame:
    """What the renderer needs of one world state (immutable, safe to hand to a render thread)."""

    q: np.ndarray
    condition: SceneCondition
    T_world_foot: np.ndarray
    thumbs: np.ndarray  # (2, 3) world
    sock: SockState
    variation: TrialVariation = NOMINAL


class DressingWorld:
    """The simulated robot in the dressing scene. Not thread-safe: one thread steps it."""

    def __init__(self, model, condition: SceneCondition | None = None, seed: int = 0,
                 q0: np.ndarray | None = None, variation: TrialVariation | None = None) -> None:
        self.model = model
        self.servo = JointServo(model, DT)
        self.dt = DT
        self._data = model.new_data()
        self._renderers: dict[tuple[int, int], Renderer] = {}
        self._arm_caps = _arm_capsule_specs(model)
        self.reset(condition or SceneCondition(), seed, q0, variation)

    # ------------------------------------------------------------------ episode
    def reset(self, condition: SceneCondition | None = None, seed: int | None = None,
              q0: np.ndarray | None = None, variation: TrialVariation | None = None) -> WorldStep:
        """Start an episode: a fresh sock in the hands, the trial's variation applied (drawn from
        (condition, seed) unless given), the arms at ``q0`` or at dressing_home moved by the variation."""
        if condition is not None:
            self.condition = condition
        if seed is not None:
            self.seed = int(seed)
        v = self.variation = draw_variation(self.condition, self.seed) if variation is None else variation
        self.foot = FootModel.of(self.condition, v)
        self.ankle_stiffness = v.ankle_stiffness(self.condition)
        self.sock_model = SockModel(self.foot, v.grip_offset_m, v.grip_rest_width_scale, self.ankle_stiffness)
        self.rng = np.random.default_rng(self.seed)
        if q0 is None:
            q = self.model.pose("dressing_home")
            if v.arm_offsets_rad:
                idx = self.model.arm_indices
                if len(v.arm_offsets_rad) != len(idx):
                    raise ValueError(f"the variation moves {len(v.arm_offsets_rad)} arm joints, the robot has {len(idx)}")
                q[idx] += np.asarray(v.arm_offsets_rad)
            q = self.servo.clip_target(q)
        else:
            q = self.servo.clip_target(q0)
        self.deflection = 0.0
        T_foot = self.foot.T_world_foot(0.0)
        thumbs = self.model.thumb_tips(q, self._data)
        sock = self.sock_model.initial(_to_foot(T_foot, thumbs))
        zero = np.zeros(self.model.n)
        tau = self.model.inverse_dynamics(q, zero, zero, self._data)
        self.last = WorldStep(0, 0.0, q, zero.copy(), tau, q.copy(), np.zeros(2), np.zeros((2, 3)), thumbs,
                              sock, T_foot, self._arm_distance(q))
        return self.last

    def step(self, q_target: np.ndarray) -> WorldStep:
        """One 20 Hz tick toward ``q_target`` (n,) rad."""
        prev = self.last
        m, d = self.model, self._data
        target = self.servo.clip_target(q_target)
        J_prev = m.thumb_jacobians(prev.q, d)
        tau_ext_prev = np.einsum("kin,ki->n", J_prev, prev.thumb_forces)
        q = self.servo.step(prev.q, target, tau_ext_prev)
        dq = (q - prev.q) / self.dt
        ddq = (dq - prev.dq) / self.dt

        T_foot = self.foot.T_world_foot(self.deflection)
        thumbs = m.thumb_tips(q, d)
        thumbs_f = _to_foot(T_foot, thumbs)
        sock = self.sock_model.step(prev.sock, thumbs_f, self.dt)
        F_foot = self.sock_model.forces(sock, thumbs_f, self.rng)
        F = F_foot @ T_foot[:3, :3].T  # world axes
        J = m.thumb_jacobians(q, d)
        tau = m.inverse_dynamics(q, dq, ddq, d) - np.einsum("kin,ki->n", J, F)
        tactile = np.linalg.norm(F, axis=1)
        arm_distance = self._arm_distance(q)

        if arm_distance < ARM_COLLISION_M:
            sock = SockModel.fail(sock, "arm_collision")
        arm = m.arm_indices
        if tactile.max() > FORCE_LIMIT_N or np.any(np.abs(tau[arm]) > TORQUE_LIMIT_FRACTION * m.effort_limit[arm]):
            sock = SockModel.fail(sock, "excessive_force")

        # the foot pitches about the heel under the sock's pull on it (reaction of the thumb forces)
        c = thumbs_f.mean(axis=0)
        moment_y = float(np.cross(c, -F_foot.sum(axis=0))[1])
        target_defl = float(np.clip(moment_y / self.ankle_stiffness, -MAX_ANKLE_DEFLECTION_RAD,
                                    MAX_ANKLE_DEFLECTION_RAD))
        self.deflection += ANKLE_LAG * (target_defl - self.deflection)

        self.last = WorldStep(prev.tick + 1, (prev.tick + 1) * self.dt, q, dq, tau, target, tactile, F, thumbs,
                              sock, T_foot, arm_distance)
        return self.last

    # ------------------------------------------------------------------ geometry
    def _arm_distance(self, q: np.ndarray) -> float:
        poses = self.model.link_poses(q, self._data)
        segs = []
        for link, T_ls, axis, half, radius in self._arm_caps:
            T = poses[link] @ T_ls
            a = T[:3, axis]
            segs.append((T[:3, 3] - a * half, T[:3, 3] + a * half, radius))
        n = len(segs) // 2
        best = np.inf
        for p0, p1, r0 in segs[:n]:
            for s0, s1, r1 in segs[n:]:
                best = min(best, _segment_distance(p0, p1, s0, s1) - r0 - r1)
        return float(best)

    def frame(self) -> SceneFrame:
        s = self.last
        return SceneFrame(s.q, self.condition, s.T_world_foot, s.thumbs, s.sock, self.variation)

    def render(self, width: int, height: int | None = None) -> RenderResult:
        """The head camera's view of the current state."""
        key = (width, height or 0)
        r = self._renderers.get(key)
        if r is None:
            r = self._renderers[key] = Renderer(width, height)
        return render_frame(self.model, self.frame(), r, self.foot)


def _to_foot(T_world_foot: np.ndarray, p_world: np.ndarray) -> np.ndarray:
    R, o = T_world_foot[:3, :3], T_world_foot[:3, 3]
    return (p_world - o) @ R


def _arm_capsule_specs(model) -> list[tuple[str, np.ndarray, int, float, float]]:
    """Capsules (link, T_link_shape, axis index, half length, radius) for the forearms and hands, left then right."""
    out = {"left": [], "right": []}
    for p in model.link_primitives():
        side = p.link.split("_", 1)[0]
        if side not in out or not p.link.endswith(tuple(f"_{c}" for c in COLLISION_LINKS)):
            continue
        if p.kind == "box":
            half = np.asarray(p.size) / 2
            axis = int(np.argmax(half))
            others = np.delete(half, axis)
            out[side].append((p.link, p.T_link_shape, axis, float(half[axis] - others.mean()), float(others.mean())))
        elif p.kind == "cylinder":
            r, length = p.size
            out[side].append((p.link, p.T_link_shape, 2, float(max(length / 2 - r, 0.0)), float(r)))
        else:
            out[side].append((p.link, p.T_link_shape, 2, 0.0, float(p.size[0])))
    if len(out["left"]) != len(out["right"]) or not out["left"]:
        raise ValueError("arm collision capsules: left and right arms differ")
    return out["left"] + out["right"]


def _segment_distance(p0, p1, q0, q1) -> float:
    """Closest distance (m) between segments p0-p1 and q0-q1."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = d1 @ d1, d2 @ d2, d2 @ r
    if a <= 1e-12 and e <= 1e-12:
        return float(np.linalg.norm(r))
    if a <= 1e-12:
        s, t = 0.0, min(max(f / e, 0.0), 1.0)
    else:
        c = d1 @ r
        if e <= 1e-12:
            t, s = 0.0, min(max(-c / a, 0.0), 1.0)
        else:
            b = d1 @ d2
            den = a * e - b * b
            s = min(max((b * f - c * e) / den, 0.0), 1.0) if den > 1e-12 else 0.0
            t = (b * s + f) / e
            if t < 0:
                t, s = 0.0, min(max(-c / a, 0.0), 1.0)
            elif t > 1:
                t, s = 1.0, min(max((b - c) / a, 0.0), 1.0)
    return float(np.linalg.norm(p0 + d1 * s - (q0 + d2 * t)))


# ---------------------------------------------------------------------- drawing
def sock_shapes(foot: FootModel, T_world_foot: np.ndarray, thumbs: np.ndarray, sock: SockState,
                variation: TrialVariation = NOMINAL) -> list[Shape]:
    """The sock's free fabric: before toe contact a bag hanging from the opening (its inside shows),
    afterwards a cuff at the opening (the part on the foot is drawn by recolouring the foot)."""
    w = max(float(np.linalg.norm(thumbs[0] - thumbs[1])), 0.02)
    lateral = (thumbs[0] - thumbs[1]) / w
    c = thumbs.mean(axis=0) + lateral * variation.grip_offset_m
    if not sock.held:  # still hanging loosely from the hands: draw it at its rest size
        w = min(w, PAPER_SOCK.rest_width * variation.grip_rest_width_scale)
    tangent = T_world_foot[:3, :3] @ foot.path_tangent(max(sock.progress, 0.0))
    tangent = tangent - (tangent @ lateral) * lateral
    tangent /= np.linalg.norm(tangent) + 1e-12
    T = frame_from_axis(c, tangent, lateral)
    sid = int(ObjectId.SOCK)
    if not sock.contact:
        return [Shape("ellipsoid_open", T, (w / 2, 0.3 * w, 0.09), SOCK_RGB, sid, "sock_bag")]
    return [Shape("tube", T, (w / 2, 0.3 * w + 0.01, 0.012), SOCK_RGB, sid, "sock_cuff")]


def render_frame(model, frame: SceneFrame, renderer: Renderer, foot: FootModel | None = None) -> RenderResult:
    """Ray-cast one SceneFrame with a (thread-owned) renderer: the trial's foot, skin and camera pose,
    then its exposure and sensor noise."""
    v = frame.variation
    foot = foot or FootModel.of(frame.condition, v)
    skin = v.skin(frame.condition)
    shapes = foot.shapes(frame.T_world_foot, skin)
    shapes += sock_shapes(foot, frame.T_world_foot, frame.thumbs, frame.sock, v)
    shapes += robot_shapes(model.link_primitives(), model.link_poses(frame.q))
    K = model.camera_intrinsics(renderer.width, renderer.height)
    cover = None
    if frame.sock.contact and frame.sock.progress > 0:
        cover = FootCover(np.linalg.inv(frame.T_world_foot), foot.path, foot.s_heel, frame.sock.progress, SOCK_RGB)
    T_cam = model.camera_pose(frame.q)
    if v.camera_rpy_deg != NOMINAL.camera_rpy_deg:
        T_cam = T_cam.copy()
        T_cam[:3, :3] = T_cam[:3, :3] @ v.camera_rotation()
    res = renderer.render(T_cam, K, shapes, frame.condition.background, skin, [footrest_shape()], cover)
    rgb = expose(res.rgb, v, frame.sock.tick)
    return res if rgb is res.rgb else RenderResult(rgb, res.object_ids, res.depth_m)
