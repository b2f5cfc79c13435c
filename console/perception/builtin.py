"""The ``builtin`` segmenter: click-seeded colour segmentation and tracking, no model, a few ms per frame.

Per object, a colour histogram (RGB, ``bins`` levels per channel, smoothed) against a background
histogram gives each pixel a probability; masks are the confident pixels connected to the clicks
(frame of the prompt) or to the previous mask (tracking). Why it holds up:

- Seeding: a flood fill from each positive click (neighbour-to-neighbour tolerance, so smooth shading
  is followed and colour edges stop it) gives the first colour sample; negative clicks add their
  colours to the background and remove the regions they sit in.
- Tracking: the previous mask, dilated by ``gate_px``, is the spatial prior; a per-pixel memory of
  the background (colours seen where no object was) rejects look-alike background, so a sock-coloured
  stripe or a skin-coloured patch never joins the mask just because it touches it.
- Occlusion: an arm covering the sock only removes pixels; the gate keeps the last well-seen extent
  of each object for a while, so the parts that reappear are picked up again.
- Colour models learn slowly from each frame's mask, following lighting and the sock's inside.

Pixel sizes are given at 128 px image width and scale with the image.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from console.perception.prompts import ObjectPrompt, PromptSet
from console.perception.segmenter import Masks, Segmenter, check_frame, check_prompts
from console.robot.state import OBJECTS, SceneTruth


@dataclass(frozen=True, kw_only=True)
class BuiltinConfig:
    bins: int = 16  # histogram levels per RGB channel (a power of two <= 64)
    flood_tolerance: int = 10  # RGB units between neighbouring pixels for the seeding flood fill
    seed_radius_px: float = 1.5  # colours within this distance of a click seed the object's model
    gate_px: float = 5.0  # how far (px) an object may move between two frames
    learn_rate: float = 0.1  # per frame, weight of the new mask's colours in the object's histogram
    bg_learn_rate: float = 0.2  # per frame, for the background histogram
    bg_tolerance: float = 20.0  # RGB distance under which a pixel matches the remembered background
    still_tolerance: float = 12.0  # summed RGB change under which a pixel keeps its previous label
    memory_frames: int = 40  # frames the last well-seen extent of an occluded object is kept
    min_probability: float = 0.5


def _smooth3(h: np.ndarray) -> np.ndarray:
    """[1, 2, 1] / 4 along each axis of a (b, b, b) histogram (so nearby colours share evidence)."""
    for axis in range(3):
        p = np.pad(h, [(1, 1) if a == axis else (0, 0) for a in range(3)])
        sl = [slice(None)] * 3
        sl[axis] = slice(0, -2)
        lo = p[tuple(sl)]
        sl[axis] = slice(2, None)
        hi = p[tuple(sl)]
        sl[axis] = slice(1, -1)
        h = 0.5 * p[tuple(sl)] + 0.25 * (lo + hi)
    return h


class _Track:
    """One object's model and state."""

    def __init__(self, nbins: int) -> None:
        self.hist = np.zeros(nbins, np.float32)  # normalised colour density of the object
        self.mask: np.ndarray | None = None  # previous frame's mask
        self.memory: np.ndarray | None = None  # last well-seen extent (for occlusions)
        self.memory_area = 0
        self.memory_age = 0
        self.prompt: ObjectPrompt | None = None


class BuiltinSegmenter(Segmenter):
    name = "builtin"
    Config = BuiltinConfig

    def __init__(self, config: BuiltinConfig | None = None) -> None:
        self.config = c = config or BuiltinConfig()
        if c.bins not in (4, 8, 16, 32, 64):
            raise ValueError(f"bins must be a power of two in 4..64, got {c.bins}")
        self._shift = 8 - int(np.log2(c.bins))
        self._nbins = c.bins ** 3
        self.reset()

    # ---- colour model ----------------------------------------------------------------------------
    def _quantise(self, rgb: np.ndarray) -> np.ndarray:
        q = (rgb >> self._shift).astype(np.int32)
        b = self.config.bins
        return (q[..., 0] * b + q[..., 1]) * b + q[..., 2]

    def _density(self, idx: np.ndarray, mask: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
        h = np.bincount(idx[mask], weights=None if weights is None else weights[mask],
                        minlength=self._nbins).astype(np.float32)
        b = self.config.bins
        h = _smooth3(h.reshape(b, b, b)).reshape(-1)
        s = h.sum()
        return h / s if s > 0 else h

    def _probability(self, k: int, idx: np.ndarray) -> np.ndarray:
        """P(object k | colour) per pixel, from the object's and the background's densities."""
        fg = self._tracks[k].hist
        others = [t.hist for j, t in enumerate(self._tracks) if j != k and t.prompt is not None]
        bg = self._bg_hist if not others else np.maximum(self._bg_hist, *others)
        lut = fg / (fg + bg + 1e-6)
        return lut[idx]

    # ---- geometry helpers --------------------------------------------------------------------------
    def _px(self, px: float) -> int:
        return max(1, int(round(px * self._width / 128.0)))

    def _dilate(self, mask: np.ndarray, px: float) -> np.ndarray:
        r = self._px(px)
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        return cv2.dilate(mask.astype(np.uint8), kernel).astype(bool)

    @staticmethod
    def _components_touching(mask: np.ndarray, keep: np.ndarray) -> np.ndarray:
        """Connected components of ``mask`` that contain a pixel of ``keep``."""
        n, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
        if n <= 1:
            return np.zeros_like(mask, bool)
        hit = np.unique(labels[keep & mask])
        hit = hit[hit > 0]
        return np.isin(labels, hit) if hit.size else np.zeros_like(mask, bool)

    def _flood(self, rgb: np.ndarray, u: float, v: float) -> np.ndarray:
        h, w = rgb.shape[:2]
        ff = np.zeros((h + 2, w + 2), np.uint8)
        tol = (self.config.flood_tolerance,) * 3
        cv2.floodFill(rgb, ff, (int(u), int(v)), 0, tol, tol, 8 | cv2.FLOODFILL_MASK_ONLY | (255 << 8))
        return ff[1:-1, 1:-1] > 0

    def _point_mask(self, size: tuple[int, int], points) -> np.ndarray:
        m = np.zeros(size, bool)
        r = max(0, int(round(self.config.seed_radius_px * self._width / 128.0)))
        for p in points:
            c, rr = int(p.u), int(p.v)
            m[max(0, rr - r):rr + r + 1, max(0, c - r):c + r + 1] = True
        return m

    # ---- Segmenter ---------------------------------------------------------------------------------
    def reset(self) -> None:
        self._tracks = [_Track(self._nbins) for _ in OBJECTS]
        self._bg_hist = np.zeros(self._nbins, np.float32)
        self._bg_rgb: np.ndarray | None = None  # (H, W, 3) int16 remembered background colour
        self._bg_valid: np.ndarray | None = None  # (H, W) bool, a background colour is remembered
        self._prev_rgb: np.ndarray | None = None  # (H, W, 3) int16 previous frame
        self._prev_label: np.ndarray | None = None  # (H, W) int8 previous object index, -1 none
        self._size: tuple[int, int] | None = None
        self._width = 128

    def set_prompts(self, frame_rgb: np.ndarray, prompts: PromptSet, truth: SceneTruth | None = None) -> Masks:
        size = check_frame(frame_rgb)
        check_prompts(prompts, size)
        if prompts.empty:
            self.reset()
            return Masks.empty(*size)
        if self._size != size:
            self.reset()
            self._size, self._width = size, size[1]
        rgb = np.ascontiguousarray(frame_rgb)
        idx = self._quantise(rgb)
        changed = [k for k, p in enumerate(prompts.objects) if self._tracks[k].prompt != p]
        for k in changed:
            p = prompts.objects[k]
            self._tracks[k] = _Track(self._nbins)
            if p.has_positive:
                self._tracks[k].prompt = p
        # Seed regions: flood fills from positive clicks minus those from negative clicks.
        seeds: dict[int, np.ndarray] = {}
        for k in changed:
            p = prompts.objects[k]
            if not p.has_positive:
                continue
            pos = [q for q in p.points if q.positive]
            neg = [q for q in p.points if not q.positive]
            region = np.zeros(size, bool)
            for q in pos:
                region |= self._flood(rgb, q.u, q.v)
            if p.box is not None:
                u0, v0, u1, v1 = (int(x) for x in p.box)
                box = np.zeros(size, bool)
                box[v0:v1 + 1, u0:u1 + 1] = True
                region &= box
            for q in neg:
                region &= ~self._flood(rgb, q.u, q.v)
            region |= self._point_mask(size, pos)
            region &= ~self._point_mask(size, neg)
            seeds[k] = region
        # Background density: everything not seeded (the first estimate), or known not to be an object.
        claimed = np.zeros(size, bool)
        for k, t in enumerate(self._tracks):
            if k in seeds:
                claimed |= self._dilate(seeds[k], 1)
            elif t.mask is not None:
                claimed |= self._dilate(t.mask, 1)
        bg = self._density(idx, ~claimed)
        neg_pts = [q for p in prompts.objects for q in p.points if not q.positive]
        if neg_pts:
            nd = self._density(idx, self._point_mask(size, neg_pts))
            bg = np.maximum(bg, nd * (bg.max() / max(nd.max(), 1e-9)))
        self._bg_hist = bg
        for k, region in seeds.items():
            self._tracks[k].hist = self._density(idx, region)
        # Two refinement passes: classify, keep what touches the positive clicks, relearn colours.
        for _ in range(2):
            for k in seeds:
                p = prompts.objects[k]
                pos = self._point_mask(size, [q for q in p.points if q.positive])
                neg = self._point_mask(size, [q for q in p.points if not q.positive])
                cand = (self._probability(k, idx) > self.config.min_probability) | pos
                cand &= ~neg
                if p.box is not None:
                    u0, v0, u1, v1 = (int(x) for x in p.box)
                    box = np.zeros(size, bool)
                    box[v0:v1 + 1, u0:u1 + 1] = True
                    cand &= box
                mask = self._components_touching(cand, pos)
                mask = self._carve_negatives(mask, neg)
                seeds[k] = mask
                self._tracks[k].hist = self._density(idx, mask)
        for k, region in seeds.items():
            t = self._tracks[k]
            t.mask = region
            t.memory, t.memory_area, t.memory_age = region, int(region.sum()), 0
        return self._finish(rgb, idx, learn=False)

    def _carve_negatives(self, mask: np.ndarray, neg: np.ndarray) -> np.ndarray:
        """Cut off the part of ``mask`` nearer (geodesically) to a negative click than to the rest."""
        if not (mask & self._dilate(neg, 1)).any():
            return mask
        # Erode until the negative's region separates, then give the split-off part back to the negative.
        m = mask.copy()
        for step in range(self._px(6)):
            m = cv2.erode(m.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
            n, labels = cv2.connectedComponents(m.astype(np.uint8), connectivity=8)
            near_neg = np.unique(labels[self._dilate(neg, 2) & m])
            near_neg = near_neg[near_neg > 0]
            if n > 2 and near_neg.size and near_neg.size < n - 1:
                keep = m & ~np.isin(labels, near_neg)
                grown = keep
                for _ in range(step + 1):  # regrow within the original mask
                    grown = cv2.dilate(grown.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool) & mask
                return grown
        return mask

    def track(self, frame_rgb: np.ndarray, truth: SceneTruth | None = None) -> Masks:
        size = check_frame(frame_rgb)
        if self._size != size or not any(t.prompt is not None for t in self._tracks):
            return Masks.empty(*size)
        rgb = np.ascontiguousarray(frame_rgb)
        idx = self._quantise(rgb)
        c = self.config
        rgbf = rgb.astype(np.int16)
        # Pixels whose colour did not change keep their label; only changed pixels are re-classified.
        still = np.abs(rgbf - self._prev_rgb).sum(axis=2) < c.still_tolerance
        like_bg = self._bg_valid & (np.abs(rgbf - self._bg_rgb).sum(axis=2) < c.bg_tolerance)
        label = np.full(size, -1, np.int8)
        best_p = np.full(size, c.min_probability, np.float32)
        for k, t in enumerate(self._tracks):
            if t.prompt is None or t.mask is None:
                continue
            prob = self._probability(k, idx)
            prob[like_bg] *= 0.2
            better = prob > best_p
            label[better] = k
            best_p[better] = prob[better]
        label = np.where(still, self._prev_label, label)
        for k, t in enumerate(self._tracks):
            if t.prompt is None or t.mask is None:
                continue
            prior = t.mask if t.memory is None else (t.mask | t.memory)
            cand = (label == k) & self._dilate(prior, c.gate_px)
            t.mask = self._components_touching(cand, self._dilate(prior, 1))
        return self._finish(rgb, idx, learn=True)

    def _finish(self, rgb: np.ndarray, idx: np.ndarray, learn: bool) -> Masks:
        """Update colour models, occlusion memory and the per-pixel memories; package the masks."""
        c = self.config
        size = rgb.shape[:2]
        masks = np.zeros((len(OBJECTS), *size), bool)
        label = np.full(size, -1, np.int8)
        for k, t in enumerate(self._tracks):
            if t.prompt is None or t.mask is None:
                continue
            masks[k] = t.mask
            label[t.mask] = k
            area = int(t.mask.sum())
            if learn and area > 0:
                t.hist = (1 - c.learn_rate) * t.hist + c.learn_rate * self._density(idx, t.mask)
            # The occlusion memory is the last extent seen at (nearly) full size; it is refreshed while
            # the object is fully seen and forgotten after ``memory_frames`` of partial view.
            t.memory_area = max(area, int(t.memory_area * 0.995))
            if area >= 0.9 * t.memory_area:
                t.memory, t.memory_age = t.mask, 0
            else:
                t.memory_age += 1
                if t.memory_age > c.memory_frames:
                    t.memory, t.memory_area, t.memory_age = t.mask, area, 0
        outside = ~self._dilate(label >= 0, 2)
        if learn:
            self._bg_hist = (1 - c.bg_learn_rate) * self._bg_hist + c.bg_learn_rate * self._density(idx, outside)
        rgbi = rgb.astype(np.int16)
        if self._bg_rgb is None:
            self._bg_rgb = rgbi.copy()
            self._bg_valid = outside.copy()
        else:
            self._bg_rgb[outside] = rgbi[outside]
            self._bg_valid |= outside
        self._prev_rgb, self._prev_label = rgbi, label
        scores = np.array([float(m.any()) for m in masks], np.float32)
        return Masks(masks, scores, masks.reshape(len(OBJECTS), -1).any(axis=1))
