"""Episodes -> aligned float32 sequences for the policy, and the min-max normaliser.

No torch here: the runner and the console use the same image preparation and bounds as training.
Images are not min-max normalised: masked depth and masks are already in [0, 1] (relative inverse
depth), and keeping them as they are lets a keypoint's z be read as the masked depth value itself.
Joint angles, torques and tactile forces are min-max normalised per channel with bounds from the
training split only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

from console.errors import UserError

VECTORS = ("angle", "torque", "tactile")  # normalised modalities, in model input order
EPISODE_FIELDS = {"angle": "q", "torque": "tau", "tactile": "tactile"}  # EpisodeFrame field per modality


def prepare_images(config, masked_depth: np.ndarray | None, masks: np.ndarray | None,
                   rgb: np.ndarray | None) -> np.ndarray:
    """Camera-resolution frames -> network images (T, O, C, S, S) float32 in [0, 1].

    masked_depth (T, 2, H, W) float32 in [0, 1] (NaN or background 0), masks (T, 2, H, W) bool,
    rgb (T, H, W, 3) uint8; only the one the variant needs is read (``config``: a PolicyConfig).
    """
    size = (config.image_size, config.image_size)
    if config.variant == "no_sam_dam":
        if rgb is None:
            raise UserError("the no_sam_dam policy needs RGB frames")
        out = np.stack([cv2.resize(f, size, interpolation=cv2.INTER_AREA) for f in rgb])
        return (out.astype(np.float32) / 255.0).transpose(0, 3, 1, 2)[:, None]
    src = masks.astype(np.float32) if config.variant == "no_dam" else masked_depth
    if src is None:
        raise UserError(f"the {config.variant} policy needs {'masks' if config.variant == 'no_dam' else 'masked depth'}")
    src = np.nan_to_num(np.asarray(src, dtype=np.float32), nan=0.0)
    t, o = src.shape[:2]
    out = np.empty((t, o, 1, *size), np.float32)
    for i in range(t):
        for j in range(o):
            img = src[i, j]
            if config.blur_sigma_px > 0:
                img = cv2.GaussianBlur(img, (0, 0), config.blur_sigma_px)
            out[i, j, 0] = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
    return np.clip(out, 0.0, 1.0)


@dataclass(frozen=True)
class Normalizer:
    """Per-channel min-max bounds of the vector modalities: x_n = (x - low) / (high - low).

    ``reference`` (a "reference" angle head, PolicyConfig.angle_output): the training targets' mean per tick,
    the origin the head's residual is measured from; the network's output means nothing without it, so it
    travels with the bounds (into the checkpoint, a fine-tune and an average).
    """

    low: dict[str, np.ndarray]  # modality -> (D,) physical units (rad, Nm, N)
    high: dict[str, np.ndarray]
    reference: np.ndarray | None = None  # (T, J) rad

    @classmethod
    def fit(cls, arrays: dict[str, np.ndarray], reference: np.ndarray | None = None) -> Normalizer:
        """arrays: modality -> (..., D) training data only. Constant channels get high = low + 1e-6."""
        low, high = {}, {}
        for name, x in arrays.items():
            flat = np.asarray(x, np.float64).reshape(-1, x.shape[-1])
            lo, hi = flat.min(0), flat.max(0)
            hi = np.where(hi - lo < 1e-6, lo + 1e-6, hi)
            low[name], high[name] = lo.astype(np.float32), hi.astype(np.float32)
        return cls(low, high, None if reference is None else np.asarray(reference, np.float32))

    def reference_at(self, ticks) -> np.ndarray:
        """The reference target at index ``ticks`` (int or (T,) ints) -> (J,) or (T, J) rad; past its end, its
        last tick (the demos' robot holds its last target)."""
        if self.reference is None:
            raise ValueError("this normaliser has no reference trajectory (not a reference angle head)")
        return self.reference[np.minimum(ticks, len(self.reference) - 1)]

    def normalize(self, name: str, x: np.ndarray) -> np.ndarray:
        lo, hi = self.low[name], self.high[name]
        return ((np.asarray(x, np.float32) - lo) / (hi - lo)).astype(np.float32)

    def denormalize(self, name: str, x: np.ndarray) -> np.ndarray:
        lo, hi = self.low[name], self.high[name]
        return (np.asarray(x, np.float32) * (hi - lo) + lo).astype(np.float32)

    def to_dict(self) -> dict:
        d = {n: {"low": self.low[n].tolist(), "high": self.high[n].tolist()} for n in self.low}
        return d if self.reference is None else d | {"reference": {"per_tick": self.reference.tolist()}}

    @classmethod
    def from_dict(cls, d: dict) -> Normalizer:
        bounds = {n: v for n, v in d.items() if n != "reference"}
        ref = d["reference"]["per_tick"] if "reference" in d else None
        return cls({n: np.asarray(v["low"], np.float32) for n, v in bounds.items()},
                   {n: np.asarray(v["high"], np.float32) for n, v in bounds.items()},
                   None if ref is None else np.asarray(ref, np.float32))


@dataclass(frozen=True)
class PolicyDataset:
    """N episodes padded to a common length T (a short episode repeats its last frame: the robot holds).

    Vectors are in physical units here; ``normalized`` gives the network's [0, 1] view.
    """

    images: np.ndarray  # (N, T, O, C, S, S) float32 in [0, 1]
    angle: np.ndarray  # (N, T, J) rad
    torque: np.ndarray  # (N, T, 14) Nm
    tactile: np.ndarray  # (N, T, Ds) N
    names: tuple[str, ...] = ()
    lengths: tuple[int, ...] = ()  # frames per episode before padding
    conditions: tuple[dict, ...] = field(default=())  # per episode: foot length, angle, background, ...
    skipped: tuple[str, ...] = ()  # unfinished or corrupted files left out by load_demos
    command: np.ndarray | None = None  # (N, T, J) rad, the arm targets sent at each tick (when recorded)

    def __post_init__(self):
        n, t = self.images.shape[:2]
        for name in VECTORS:
            a = getattr(self, name)
            if a.ndim != 3 or a.shape[:2] != (n, t):
                raise UserError(f"policy data: {name} has shape {a.shape}, expected ({n}, {t}, D)")
        if t < 2:
            raise UserError(f"policy data: episodes need at least 2 frames, got {t}")

    @property
    def mask_sources(self) -> tuple[str, ...]:
        """Per episode, which masks it holds (EpisodeMeta.mask_source; "unknown" when not recorded)."""
        return tuple(c.get("mask_source") or "unknown" for c in self.conditions) or ("unknown",)

    @property
    def num_episodes(self) -> int:
        return self.images.shape[0]

    @property
    def num_steps(self) -> int:
        return self.images.shape[1]

    def subset(self, idx: Sequence[int]) -> PolicyDataset:
        idx = list(idx)
        pick = lambda seq: tuple(seq[i] for i in idx) if seq else ()  # noqa: E731
        return PolicyDataset(self.images[idx], self.angle[idx], self.torque[idx], self.tactile[idx],
                             pick(self.names), pick(self.lengths), pick(self.conditions),
                             command=None if self.command is None else self.command[idx])

    def normalized(self, norm: Normalizer, angle_target: str = "measured", output: str = "absolute",
                   horizon: int = 1) -> dict[str, np.ndarray]:
        """Network inputs/targets: images plus the vectors mapped to [0, 1] by ``norm``.

        ``angle_target="command"`` adds ``angle_target``: at step t + 1 the target sent at t. A
        compliant joint (joint 7) lags its target, so a policy that learned the next *measured* angle
        and sends it as the target lags twice; learning the command avoids that. ``output`` (the
        config's ``angle_output``): "delta" makes that target minus the measured angle at t, normalised
        as ``angle_delta``; "hybrid" puts the absolute and the delta target side by side; "reference" makes
        it the target minus ``norm.reference`` at its tick, normalised as ``angle_residual``. ``horizon`` k:
        the target after step t is the one of step t + k - 1 (``next_angle_target``).
        """
        out = {"images": self.images}
        out.update({n: norm.normalize(n, getattr(self, n)) for n in VECTORS})
        target = self.next_angle_target(angle_target, horizon)
        absolute = norm.normalize("angle", target)
        if output == "reference":
            residual = target - norm.reference_at(np.arange(self.num_steps))
            out["angle_target"] = norm.normalize("angle_residual", residual)
        elif output != "absolute":
            delta = norm.normalize("angle_delta", self.angle_delta(target))
            out["angle_target"] = delta if output == "delta" else np.concatenate([absolute, delta], -1)
        elif angle_target == "command" or horizon > 1:
            out["angle_target"] = absolute
        return out

    def next_angle_target(self, angle_target: str, horizon: int = 1) -> np.ndarray:
        """(N, T, J) rad: at index t + 1 the angle the policy should reach ``horizon`` ticks after step t
        (the last frame beyond the end; index 0: the first angle)."""
        if angle_target == "measured":
            base = self.angle
        elif angle_target != "command":
            raise UserError(f"unknown angle target {angle_target!r}; choose measured or command")
        elif self.command is None:
            raise UserError("these episodes carry no commands; train with the measured angle as target")
        else:
            base = np.concatenate([self.angle[:, :1], self.command[:, :-1]], 1)
        if horizon == 1:
            return base
        t = base.shape[1]
        ahead = np.minimum(np.arange(t) + horizon - 1, t - 1)
        ahead[0] = 0
        return base[:, ahead]

    def angle_delta(self, target: np.ndarray) -> np.ndarray:
        """(N, T, J) rad: at index t + 1 ``target[t + 1]`` minus the measured angle at t (index 0: zero)."""
        return np.concatenate([np.zeros_like(self.angle[:, :1]), target[:, 1:] - self.angle[:, :-1]], 1)

    def summary(self) -> dict:
        """What the checkpoint records about its training data."""
        return {"episodes": list(self.names), "count": self.num_episodes, "steps": self.num_steps,
                "lengths": list(self.lengths), "conditions": list(self.conditions), "skipped": list(self.skipped)}

    @classmethod
    def from_sequences(cls, config, episodes: Sequence[dict], names: Sequence[str] = (),
                       conditions: Sequence[dict] = ()) -> PolicyDataset:
        """Build from per-episode arrays at camera resolution.

        Each dict holds ``q`` (T, 14), ``tau`` (T, 14), ``tactile`` (T, Ds) and what the variant needs:
        ``masks`` (T, 2, H, W) bool and ``depth`` (T, H, W) or ``masked_depth`` (T, 2, H, W), or ``rgb``.
        """
        if not episodes:
            raise UserError("policy data: no episodes")
        per, commands = [], []
        for ep in episodes:
            md = ep.get("masked_depth")
            if md is None and "masks" in ep and "depth" in ep and config.variant != "no_dam":
                md = masked_depth(ep["masks"], ep["depth"])
            imgs = prepare_images(config, md, ep.get("masks"), ep.get("rgb"))
            vec = {n: np.asarray(ep[EPISODE_FIELDS[n]], np.float32) for n in VECTORS}
            lengths = {len(imgs), *(len(v) for v in vec.values())}
            if len(lengths) != 1:
                raise UserError(f"policy data: episode arrays have different lengths {sorted(lengths)}")
            per.append((imgs, vec))
            commands.append(None if ep.get("command") is None else np.asarray(ep["command"], np.float32))
        t = max(len(imgs) for imgs, _ in per)
        pad = lambda a: np.concatenate([a, np.repeat(a[-1:], t - len(a), 0)]) if len(a) < t else a  # noqa: E731
        command = None if any(c is None for c in commands) else np.stack([pad(c) for c in commands])
        return cls(np.stack([pad(i) for i, _ in per]),
                   *(np.stack([pad(v[n]) for _, v in per]) for n in VECTORS),
                   names=tuple(names), lengths=tuple(len(i) for i, _ in per), conditions=tuple(conditions),
                   command=command)


def masked_depth(masks: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """masks (T, 2, H, W) bool, depth (T, H, W) -> (T, 2, H, W) float32: depth inside each mask, else 0."""
    return np.where(masks, np.nan_to_num(depth, nan=0.0)[:, None], 0.0).astype(np.float32)


def load_demos(folder: str | Path, config) -> PolicyDataset:
    """Every complete episode in ``folder`` (sorted by name) as a dataset; unfinished/corrupted are skipped."""
    from console.data.episodes import list_episodes, open_episode

    folder = Path(folder)
    if not folder.is_dir():
        raise UserError(f"demos folder {folder} does not exist")
    listing = list_episodes(folder)
    paths = sorted(Path(p) for p in listing.complete)
    if not paths:
        raise UserError(f"no complete episodes in {folder}")
    need = {"no_sam_dam": ("rgb",), "no_dam": ("masks",)}.get(config.variant, ("masks", "depth"))
    episodes, names, conditions = [], [], []
    for path in paths:
        with open_episode(path) as ep:
            if not ep.meta.segmented and "masks" in need:
                raise UserError(f"episode {path} is unsegmented (imported without masks): click the sock and the foot on its first frame in the console (Record > Segment a recording) or import it with --prompts FILE")
            episodes.append({f: ep.array(f) for f in (*need, "q", "tau", "tactile", "command")})
            m = ep.meta
        names.append(path.name)
        conditions.append({"foot_length_cm": m.foot_length_cm, "foot_angle_deg": m.foot_angle_deg,
                           "background": m.background, "motion_pattern": m.motion_pattern, "source": m.source,
                           "mask_source": m.mask_source, "seed": m.seed})
    ds = PolicyDataset.from_sequences(config, episodes, names, conditions)
    skipped = tuple(p.name for p in (*listing.unfinished, *listing.corrupted))
    return replace(ds, skipped=skipped) if skipped else ds


def held_out_split(dataset: PolicyDataset, held_out: int, seed: int = 0) -> tuple[list[int], list[int]]:
    """(train, held-out) episode indices; held-out ones are drawn from different foot angles when possible."""
    n = dataset.num_episodes
    if held_out <= 0 or n <= held_out:
        return list(range(n)), []
    rng = np.random.default_rng(seed)
    keys = [str(c.get("foot_angle_deg")) if c else "" for c in dataset.conditions] or [""] * n
    groups: dict[str, list[int]] = {}
    for i in rng.permutation(n):
        groups.setdefault(keys[i], []).append(int(i))
    order = sorted(groups)
    picked: list[int] = []
    while len(picked) < held_out:
        for key in order:
            if groups[key] and len(picked) < held_out:
                picked.append(groups[key].pop())
    return [i for i in range(n) if i not in picked], sorted(picked)


def synthetic_episodes(count: int, steps: int, height: int = 48, width: int = 64, seed: int = 0) -> list[dict]:
    """Demo-shaped episodes with learnable structure, for tests and benchmarks (not a simulator).

    A foot disc sits at a per-episode position; a sock disc moves toward it and then along it. The arm
    angles follow the sock's image position, torques and tactile rise once the discs overlap. Arrays are
    in the episode-file layout: masks (T, 2, H, W) bool, depth (T, H, W), rgb, q, tau, tactile, command.
    """
    rng = np.random.default_rng(seed)
    rows, cols = np.mgrid[0:height, 0:width].astype(np.float32)
    out = []
    for _ in range(count):
        foot = np.array([rng.uniform(0.55, 0.75), rng.uniform(0.4, 0.6)], np.float32)  # (x, y) in [0, 1]
        start = np.array([rng.uniform(0.1, 0.25), rng.uniform(0.2, 0.4)], np.float32)
        s = np.linspace(0.0, 1.0, steps, dtype=np.float32)[:, None]
        sock = start + s * (foot + [0.1, 0.05] - start)  # (T, 2)
        dist = lambda c: (cols / (width - 1) - c[0]) ** 2 + (rows / (height - 1) - c[1]) ** 2  # noqa: E731
        foot_mask = dist(foot) < 0.02
        masks = np.zeros((steps, 2, height, width), bool)
        masks[:, 1] = foot_mask
        for t in range(steps):
            masks[t, 0] = dist(sock[t]) < 0.01
        depth = np.broadcast_to((0.3 + 0.5 * rows / height)[None], (steps, height, width)).copy()
        depth[:, foot_mask] += 0.1
        contact = np.clip((s[:, 0] - 0.5) * 2.0, 0.0, 1.0)
        base = rng.uniform(-0.2, 0.2, 14).astype(np.float32)
        q = base + np.concatenate([np.repeat(sock[:, :1], 7, 1), np.repeat(sock[:, 1:], 7, 1)], 1) * 0.8
        tau = contact[:, None] * rng.uniform(1.0, 3.0, 14).astype(np.float32)
        tactile = np.stack([contact * 19.0, contact * 21.0], 1)
        rgb = np.zeros((steps, height, width, 3), np.uint8)
        rgb[..., 0] = masks[:, 0] * 200
        rgb[..., 1] = masks[:, 1] * 180
        rgb[..., 2] = 40
        noise = lambda a, std: (a + rng.normal(0, std, a.shape)).astype(np.float32)  # noqa: E731
        command = np.concatenate([q[1:], q[-1:]]).astype(np.float32)  # the target sent: the next angle
        out.append({"masks": masks, "depth": np.clip(depth, 0, 1).astype(np.float32), "rgb": rgb,
                    "q": noise(q, 0.005), "tau": noise(tau, 0.05), "tactile": noise(tactile, 0.2),
                    "command": command})
    return out
