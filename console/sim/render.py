"""The head camera: vectorised numpy ray casting of analytic shapes (no GL).

Each shape's rays are intersected in its unit space (one 3x3 map per shape), only over the image
window its bounding sphere projects to, so off-screen links and links behind the camera cost nothing.
The floor, wall and footrest depend only on the camera pose and the background, so that layer is cached
and each frame casts only the robot, the foot and the sock against it. One ``Renderer`` per thread.

Outputs: RGB uint8, per-pixel ``ObjectId`` uint8, metric z-depth float32 (distance along the optical
axis, 0 where a ray hits nothing).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from console.errors import UserError
from console.robot.state import ObjectId
from console.sim.scene import TEXTURE_METRES, TEXTURE_SIZE, background_texture
from console.sim.shapes import Shape

MIN_WIDTH, MAX_WIDTH = 64, 480
AMBIENT = 0.35
LIGHT_DIR = np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0])
WALL_X = 1.8  # m, a wall facing the robot behind the participant
WALL_TOP_Z = 2.6
SKY_RGB = np.array([0.08, 0.08, 0.10], dtype=np.float32)
EPS = 1e-6
NEAR = 0.01  # m, near clipping plane for the culling windows
_UNIT_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
_EDGES = np.array([[i, j] for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1])
SKIPPED_LINK_PREFIXES = ("head/",)  # the camera sits in the face box: never draw the head from inside


@dataclass(frozen=True)
class RenderResult:
    """One camera frame: ``rgb`` (H, W, 3) uint8, ``object_ids`` (H, W) uint8 ObjectId, ``depth_m`` (H, W)
    float32 metres along the optical axis (0 = no hit)."""

    rgb: np.ndarray
    object_ids: np.ndarray
    depth_m: np.ndarray


@dataclass(frozen=True)
class FootCover:
    """Which part of the foot the sock covers: foot pixels whose sock-path arc length is <= ``progress``.

    ``T_foot_world`` (4, 4); ``path`` (3, 3) toe, heel, shin-end in the foot frame; ``s_heel`` m.
    """

    T_foot_world: np.ndarray
    path: np.ndarray
    s_heel: float
    progress: float
    rgb: tuple[float, float, float]


def image_height(width: int) -> int:
    """The 4:3 camera's height for a width."""
    return int(round(width * 3 / 4))


def check_width(width: int) -> int:
    if not isinstance(width, (int, np.integer)) or not MIN_WIDTH <= int(width) <= MAX_WIDTH:
        raise UserError(f"image width must be an integer within {MIN_WIDTH}-{MAX_WIDTH} px, got {width!r}")
    return int(width)


def relative_inverse_depth(depth_m: np.ndarray) -> np.ndarray:
    """Metric z-depth (H, W) -> relative inverse depth float32 in [0, 1], min-max over valid pixels.

    This is the sim's Depth signal, the same kind of output as Depth Anything (near = 1). Pixels with
    no hit (depth 0) are 0; a frame whose valid pixels all share one depth gives 1 on them.
    """
    z = np.asarray(depth_m, dtype=np.float32)
    valid = z > 0
    out = np.zeros(z.shape, dtype=np.float32)
    if not valid.any():
        return out
    inv = np.zeros(z.shape, dtype=np.float32)
    inv[valid] = 1.0 / z[valid]
    lo, hi = float(inv[valid].min()), float(inv[valid].max())
    out[valid] = (inv[valid] - lo) / (hi - lo) if hi > lo else 1.0
    return out


def robot_shapes(primitives, link_poses: dict[str, np.ndarray]) -> list[Shape]:
    """The robot's ``LinkPrimitive`` list placed by ``link_poses`` (T_world_link) as shapes (id ROBOT)."""
    out: list[Shape] = []
    rid = int(ObjectId.ROBOT)
    for p in primitives:
        if p.link.startswith(SKIPPED_LINK_PREFIXES) or p.link not in link_poses:
            continue
        T = link_poses[p.link] @ p.T_link_shape
        if p.kind == "box":
            kind, size = "box", (p.size[0] / 2, p.size[1] / 2, p.size[2] / 2)
        elif p.kind == "cylinder":
            kind, size = "cylinder", (p.size[0], p.size[0], p.size[1] / 2)
        else:
            kind, size = "ellipsoid", (p.size[0],) * 3
        out.append(Shape(kind, T, size, tuple(p.rgba[:3]), rid, p.link))
    return out


class Renderer:
    """Ray caster for one image size. Not thread-safe: each thread owns its renderer."""

    def __init__(self, width: int, height: int | None = None) -> None:
        self.width = check_width(width)
        self.height = image_height(self.width) if height is None else int(height)
        self._cam_key: bytes | None = None
        self._static: tuple | None = None
        self._static_key: tuple | None = None

    # ------------------------------------------------------------------ camera
    def _set_camera(self, T_world_camera: np.ndarray, K: np.ndarray) -> None:
        key = np.asarray(T_world_camera, dtype=np.float64).tobytes() + np.asarray(K, dtype=np.float64).tobytes()
        if key == self._cam_key:
            return
        H, W = self.height, self.width
        v, u = np.mgrid[0:H, 0:W].astype(np.float64)
        x = (u + 0.5 - K[0, 2]) / K[0, 0]
        y = (v + 0.5 - K[1, 2]) / K[1, 1]
        d_cam = np.stack([x, y, np.ones_like(x)], axis=-1)
        d_cam /= np.linalg.norm(d_cam, axis=-1, keepdims=True)
        R = T_world_camera[:3, :3]
        self._dirs = (d_cam @ R.T).astype(np.float64)  # (H, W, 3) unit world directions
        self._cos = d_cam[..., 2].astype(np.float32)  # t -> z-depth factor
        self._origin = np.asarray(T_world_camera[:3, 3], dtype=np.float64)
        self._T_camera_world = np.linalg.inv(T_world_camera)
        self._K = np.asarray(K, dtype=np.float64)
        self._cam_key = key
        self._static_key = None

    def _window(self, shape: Shape) -> tuple[int, int, int, int] | None:
        """Pixel window (v0, v1, u0, u1) containing the shape's bounding box, None if not in view.

        The box's corners are clipped at a near plane, so links behind the camera or crossing its
        plane cost only what is really in front.
        """
        T = self._T_camera_world[:3, :3] @ shape.T_world_shape[:3, :3]
        c = self._T_camera_world[:3, :3] @ shape.centre + self._T_camera_world[:3, 3]
        corners = c + (_UNIT_CORNERS * np.asarray(shape.size)) @ T.T  # (8, 3) camera frame
        z = corners[:, 2]
        if z.max() <= NEAR:
            return None
        pts = corners[z > NEAR]
        if z.min() <= NEAR:  # add the points where box edges cross the near plane
            a, b = corners[_EDGES[:, 0]], corners[_EDGES[:, 1]]
            cross = (a[:, 2] - NEAR) * (b[:, 2] - NEAR) < 0
            if cross.any():
                a, b = a[cross], b[cross]
                f = (NEAR - a[:, 2]) / (b[:, 2] - a[:, 2])
                pts = np.vstack([pts, a + (b - a) * f[:, None]])
        K = self._K
        us = K[0, 0] * pts[:, 0] / pts[:, 2] + K[0, 2]
        vs = K[1, 1] * pts[:, 1] / pts[:, 2] + K[1, 2]
        H, W = self.height, self.width
        u0, u1 = max(int(np.floor(us.min())), 0), min(int(np.ceil(us.max())) + 1, W)
        v0, v1 = max(int(np.floor(vs.min())), 0), min(int(np.ceil(vs.max())) + 1, H)
        if u0 >= u1 or v0 >= v1:
            return None
        return v0, v1, u0, u1

    # ------------------------------------------------------------------ static layer
    def _static_layer(self, background: str, skin_rgb, static_shapes: list[Shape]):
        key = (background, tuple(skin_rgb), tuple((s.name, s.centre.tobytes(), s.size) for s in static_shapes))
        if self._static_key == key and self._static is not None:
            return self._static
        H, W = self.height, self.width
        D, o = self._dirs, self._origin
        tex = background_texture(background, tuple(skin_rgb))
        zbuf = np.full((H, W), np.inf)
        rgb = np.empty((H, W, 3), dtype=np.float32)
        rgb[:] = SKY_RGB
        ids = np.zeros((H, W), dtype=np.uint8)
        # floor z = 0 (normal +z) and the wall x = WALL_X (normal -x), both textured
        dz = D[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t_floor = np.where(dz < -EPS, -o[2] / dz, np.inf)
            t_wall = np.where(D[..., 0] > EPS, (WALL_X - o[0]) / D[..., 0], np.inf)
        wall_z = o[2] + t_wall * dz
        t_wall = np.where((wall_z >= 0) & (wall_z <= WALL_TOP_Z), t_wall, np.inf)
        for t_plane, (a, b), normal, gain in ((t_floor, (0, 1), np.array([0.0, 0.0, 1.0]), 1.0),
                                              (t_wall, (1, 2), np.array([-1.0, 0.0, 0.0]), 0.8)):
            m = t_plane < zbuf
            if not m.any():
                continue
            t = t_plane[m]
            p = o + D[m] * t[:, None]
            iu = ((p[:, a] / TEXTURE_METRES) % 1.0 * TEXTURE_SIZE).astype(int) % TEXTURE_SIZE
            iv = ((p[:, b] / TEXTURE_METRES) % 1.0 * TEXTURE_SIZE).astype(int) % TEXTURE_SIZE
            shade = AMBIENT + (1 - AMBIENT) * abs(float(normal @ LIGHT_DIR))
            rgb[m] = tex[iv, iu] * np.float32(shade * gain)
            zbuf[m] = t
        for shape in static_shapes:
            self._cast(shape, zbuf, rgb, ids)
        self._static = (zbuf, rgb, ids)
        self._static_key = key
        return self._static

    # ------------------------------------------------------------------ casting
    def _cast(self, shape: Shape, zbuf: np.ndarray, rgb: np.ndarray, ids: np.ndarray,
              hit_t: np.ndarray | None = None) -> None:
        win = self._window(shape)
        if win is None:
            return
        v0, v1, u0, u1 = win
        D = self._dirs[v0:v1, u0:u1].reshape(-1, 3)
        R = shape.T_world_shape[:3, :3]
        inv_s = 1.0 / np.asarray(shape.size, dtype=np.float64)
        M = R * inv_s[None, :]  # rows of d @ M are the unit-space directions
        o = ((self._origin - shape.centre) @ R) * inv_s
        d = D @ M
        t = _intersect(shape.kind, o, d)
        zb = zbuf[v0:v1, u0:u1].reshape(-1)
        win_mask = t < zb
        if not win_mask.any():
            return
        idx = np.flatnonzero(win_mask)
        tw = t[idx]
        p = o + d[idx] * tw[:, None]
        n_local = _normal(shape.kind, p)
        n = (n_local * inv_s[None, :]) @ R.T
        n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-12
        shade = (AMBIENT + (1 - AMBIENT) * np.abs(n @ LIGHT_DIR)).astype(np.float32)
        cols = np.asarray(shape.rgb, dtype=np.float32)[None, :] * shade[:, None]
        W = u1 - u0
        rr, cc = idx // W + v0, idx % W + u0
        zbuf[rr, cc] = tw
        rgb[rr, cc] = cols
        ids[rr, cc] = shape.object_id
        if hit_t is not None:
            hit_t[rr, cc] = tw

    def render(self, T_world_camera: np.ndarray, K: np.ndarray, shapes: list[Shape], background: str,
               skin_rgb, static_shapes: list[Shape] = (), cover: FootCover | None = None) -> RenderResult:
        """Cast one frame. ``static_shapes`` (the footrest) are cached with the floor and wall;
        ``cover`` recolours the foot pixels the sock covers (id SOCK)."""
        self._set_camera(np.asarray(T_world_camera, dtype=np.float64), np.asarray(K, dtype=np.float64))
        z0, rgb0, ids0 = self._static_layer(background, skin_rgb, list(static_shapes))
        zbuf, rgb, ids = z0.copy(), rgb0.copy(), ids0.copy()
        for shape in shapes:
            self._cast(shape, zbuf, rgb, ids)
        if cover is not None:
            self._cover_foot(cover, zbuf, rgb, ids)
        hit = np.isfinite(zbuf)
        depth = np.where(hit, zbuf * self._cos, 0.0).astype(np.float32)
        out = np.clip(rgb * 255.0 + 0.5, 0, 255).astype(np.uint8)
        return RenderResult(out, ids, depth)

    def _cover_foot(self, cover: FootCover, zbuf, rgb, ids) -> None:
        rr, cc = np.nonzero(ids == ObjectId.FOOT)
        if rr.size == 0 or cover.progress <= 0:
            return
        p = self._origin + self._dirs[rr, cc] * zbuf[rr, cc][:, None]
        pf = p @ cover.T_foot_world[:3, :3].T + cover.T_foot_world[:3, 3]
        s = _path_arclength(pf, cover.path, cover.s_heel)
        on = s <= cover.progress
        if not on.any():
            return
        r2, c2 = rr[on], cc[on]
        grey = rgb[r2, c2].mean(axis=1, keepdims=True)  # keep the shading of the foot underneath
        skin_lum = max(float(np.mean(rgb[r2, c2])), 1e-3)
        rgb[r2, c2] = np.asarray(cover.rgb, dtype=np.float32)[None, :] * np.clip(grey / skin_lum, 0.5, 1.5)
        ids[r2, c2] = ObjectId.SOCK


def _path_arclength(p: np.ndarray, path: np.ndarray, s_heel: float) -> np.ndarray:
    """(N,) arc length of the closest point on the two-leg sock path for foot-frame points (N, 3)."""
    p0, p1, p2 = path
    best_s = np.empty(len(p))
    best_d = np.full(len(p), np.inf)
    for a, b, s0, clamp_lo in ((p0, p1, 0.0, -np.inf), (p1, p2, s_heel, 0.0)):
        d = b - a
        ln = float(np.linalg.norm(d))
        u = np.clip((p - a) @ d / ln, clamp_lo, ln)
        q = a + np.outer(u / ln, d)
        dist = np.linalg.norm(p - q, axis=1)
        better = dist < best_d
        best_d[better] = dist[better]
        best_s[better] = s0 + u[better]
    return best_s


def _intersect(kind: str, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(M,) nearest positive ray parameter of rays o + t d (unit space) with a unit shape; inf = miss."""
    with np.errstate(divide="ignore", invalid="ignore"):
        if kind in ("ellipsoid", "ellipsoid_open"):
            a = np.einsum("ij,ij->i", d, d)
            b = d @ o
            c = float(o @ o) - 1.0
            disc = b * b - a * c
            sq = np.sqrt(np.maximum(disc, 0.0))
            t1 = (-b - sq) / a
            t2 = (-b + sq) / a
            ok = disc >= 0
            if kind == "ellipsoid_open":  # the cap z' > 0 is cut away: a hit there falls through to the back
                ok1 = ok & (t1 > EPS) & (o[2] + t1 * d[:, 2] <= 0)
                ok2 = ok & (t2 > EPS) & (o[2] + t2 * d[:, 2] <= 0)
            else:
                ok1 = ok & (t1 > EPS)
                ok2 = ok & (t2 > EPS)
            return np.where(ok1, t1, np.where(ok2, t2, np.inf))
        if kind in ("cylinder", "tube"):
            a = d[:, 0] ** 2 + d[:, 1] ** 2
            b = d[:, 0] * o[0] + d[:, 1] * o[1]
            c = o[0] ** 2 + o[1] ** 2 - 1.0
            disc = b * b - a * c
            sq = np.sqrt(np.maximum(disc, 0.0))
            best = np.full(len(d), np.inf)
            for t in ((-b - sq) / a, (-b + sq) / a):
                z = o[2] + t * d[:, 2]
                ok = (disc >= 0) & (t > EPS) & (np.abs(z) <= 1.0) & (t < best)
                best = np.where(ok, t, best)
            if kind == "cylinder":
                for zc in (-1.0, 1.0):
                    t = (zc - o[2]) / d[:, 2]
                    x = o[0] + t * d[:, 0]
                    y = o[1] + t * d[:, 1]
                    ok = (t > EPS) & (x * x + y * y <= 1.0) & (t < best)
                    best = np.where(ok, t, best)
            return best
        # box: slab test
        inv = 1.0 / d
        t_a = (-1.0 - o) * inv
        t_b = (1.0 - o) * inv
        t_near = np.minimum(t_a, t_b).max(axis=1)
        t_far = np.maximum(t_a, t_b).min(axis=1)
        ok = (t_near <= t_far) & (t_far > EPS)
        return np.where(ok, np.where(t_near > EPS, t_near, t_far), np.inf)


def _normal(kind: str, p: np.ndarray) -> np.ndarray:
    """(M, 3) unit-space surface normals at hit points ``p`` (sign irrelevant: shading is two-sided)."""
    if kind in ("ellipsoid", "ellipsoid_open"):
        return p
    if kind == "tube":
        return np.stack([p[:, 0], p[:, 1], np.zeros(len(p))], axis=1)
    if kind == "cylinder":
        cap = np.abs(p[:, 2]) > 1.0 - 1e-6
        n = np.stack([p[:, 0], p[:, 1], np.zeros(len(p))], axis=1)
        n[cap] = np.stack([np.zeros(cap.sum()), np.zeros(cap.sum()), np.sign(p[cap, 2])], axis=1)
        return n
    ax = np.argmax(np.abs(p), axis=1)
    n = np.zeros_like(p)
    n[np.arange(len(p)), ax] = np.sign(p[np.arange(len(p)), ax])
    return n
