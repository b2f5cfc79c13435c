"""The ``builtin`` segmenter: click-seeded colour segmentation and tracking, no model, a few ms per frame.

Colour: each pixel is (chromaticity r/sum, g/sum, brightness). Shading scales a surface's RGB, so an
object is a tight chromaticity cluster whatever its lighting. Per object, a smoothed histogram of its
colours against those of its surroundings (a ring around it), of the other object and (damped) of the
whole background gives each pixel a probability.

- Seeding (the prompt frame): a flood fill from each positive click with the largest neighbour
  tolerance before the fill balloons (a leak into a look-alike neighbour) or reaches a negative click;
  when even the tightest fill reaches a negative click, a watershed on the image splits the region
  between the clicks. Colour then adds a thin band the fill missed.
- Tracking: pixels whose colour did not change keep their label; changed pixels are classified, gated
  by the previous mask dilated by ``gate_px`` and kept when connected to it. A per-pixel memory of the
  background (colours seen where no object was) rejects look-alike background, so a sock-coloured
  stripe or a skin-coloured patch does not join the mask just because it touches it.
- Occlusion: an arm covering the sock only removes pixels; the gate also keeps the last well-seen
  extent of each object for ``memory_frames``, so parts that reappear are picked up again; an object
  lost altogether is looked for in the whole image.
- Colour models learn slowly from each frame's mask, only colours the prompt frame's model accepts
  (no drift into an occluder).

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
    chroma_bins: int = 32  # histogram levels per chromaticity axis (r/sum, g/sum; a power of two)
    value_bins: int = 8  # histogram levels of brightness (shading changes it, not the chromaticity)
    flood_value_factor: float = 4.0  # brightness may step this many times the chroma tolerance (shading)
    flood_tolerances: tuple[int, ...] = (4, 6, 9, 13, 18, 24)  # feature steps between neighbours, in turn
    flood_growth: float = 1.4  # a fill that grows more than this from one tolerance to the next leaked
    refine_px: float = 2.0  # how far colour may extend the flood region on the prompt frame
    ring_px: float = 10.0  # width of the surroundings whose colours compete with an object's
    global_weight: float = 0.3  # weight of the whole background's colours against an object's
    seed_radius_px: float = 1.5  # colours within this distance of a click seed the object's model
    gate_px: float = 5.0  # how far (px) an object may move between two frames
    learn_rate: float = 0.1  # per frame, weight of the new mask's colours in the object's histogram
    bg_learn_rate: float = 0.2  # per frame, for the background histogram
    bg_tolerance: float = 20.0  # RGB distance under which a pixel matches the remembered background
    still_tolerance: float = 12.0  # summed RGB change under which a pixel keeps its previous label
    memory_frames: int = 40  # frames the last well-seen extent of an occluded object is kept
    min_probability: float = 0.5
    compare_sigma_px: float = 0.6  # blur before the per-pixel stillness/background tests: sensor noise
    min_area_px: float = 3.0  # a mask smaller than this (px at 128 px width) is noise: dropped
    reacquire_px: float = 6.0  # smallest region (px at 128 px width) that re-finds a lost object


def _smooth3(h: np.ndarray) -> np.ndarray:
    """[1, 2, 1] / 4 along each axis of a (b, b, b) histogram (so nearby colours share evidence)."""
    for axis in range(3):
        h = np.moveaxis(h, axis, 0)
        out = 0.5 * h
        out[1:] += 0.25 * h[:-1]
        out[:-1] += 0.25 * h[1:]
        h = np.moveaxis(out, 0, axis)
    return h


class _Track:
    """One object's model and state."""

    def __init__(self, nbins: int) -> None:
        self.hist = np.zeros(nbins, np.float32)  # normalised colour density of the object
        self.ring_hist = np.zeros(nbins, np.float32)  # ... of its surroundings
        self.mask: np.ndarray | None = None  # previous frame's mask
        self.memory: np.ndarray | None = None  # last well-seen extent (for occlusions)
        self.memory_area = 0
        self.memory_age = 0
        self.prompt: ObjectPrompt | None = None
        self.anchor = np.zeros(nbins, np.float32)  # P(object | colour) as seen on the prompt frame


class BuiltinSegmenter(Segmenter):
    name = "builtin"
    Config = BuiltinConfig

    def __init__(self, config: BuiltinConfig | None = None) -> None:
        self.config = c = config or BuiltinConfig()
        for n in (c.chroma_bins, c.value_bins):
            if n not in (2, 4, 8, 16, 32, 64, 128):
                raise ValueError(f"histogram bins must be a power of two in 2..128, got {n}")
        self._cshift = 8 - int(np.log2(c.chroma_bins))
        self._vshift = 8 - int(np.log2(c.value_bins))
        self._shape = (c.chroma_bins, c.chroma_bins, c.value_bins)
        self._nbins = c.chroma_bins ** 2 * c.value_bins
        self.reset()

    # ---- colour model ----------------------------------------------------------------------------
    @staticmethod
    def features(rgb: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8: chromaticity r/sum and g/sum (x 1.5 x 255) and brightness sum/3.

        Lambert shading scales a surface's RGB, so its chromaticity stays put while brightness moves:
        one object is one tight cluster in the first two channels. Near-black pixels get grey.
        """
        x = rgb.astype(np.float32)
        total = x.sum(axis=2)
        inv = np.where(total > 24.0, 1.0 / np.maximum(total, 1.0), 0.0)
        f = np.empty(rgb.shape, np.uint8)
        f[..., 0] = np.clip(np.where(inv > 0, x[..., 0] * inv, 1 / 3) * 382.5, 0, 255)
        f[..., 1] = np.clip(np.where(inv > 0, x[..., 1] * inv, 1 / 3) * 382.5, 0, 255)
        f[..., 2] = total * (1.0 / 3.0)
        return f

    def _comparable(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W, 3) int16 colours for the per-pixel change tests, smoothed so that a camera's sensor
        noise (a few levels per pixel and frame) does not read as change."""
        sigma = self.config.compare_sigma_px
        return (cv2.GaussianBlur(rgb, (0, 0), sigma) if sigma > 0 else rgb).astype(np.int16)

    def _quantise(self, rgb: np.ndarray) -> np.ndarray:
        f = self.features(rgb)
        self._feat = f
        c, v = self.config.chroma_bins, self.config.value_bins
        return ((f[..., 0] >> self._cshift).astype(np.int32) * c + (f[..., 1] >> self._cshift)) * v + (
            f[..., 2] >> self._vshift)

    def _density(self, idx: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Normalised, smoothed histogram of the colours of ``mask``'s pixels."""
        h = np.bincount(idx[mask], minlength=self._nbins).astype(np.float32)
        h = _smooth3(h.reshape(self._shape)).reshape(-1)
        s = h.sum()
        return h / s if s > 0 else h

    def _probability(self, k: int, idx: np.ndarray) -> np.ndarray:
        """P(object k | colour) per pixel: the object's density against its surroundings' (a ring around
        it), the whole background's (damped) and the other objects'."""
        return self._lut(k)[idx]

    def _lut(self, k: int) -> np.ndarray:
        t = self._tracks[k]
        others = [o.hist for j, o in enumerate(self._tracks) if j != k and o.prompt is not None]
        bg = np.maximum.reduce([t.ring_hist, self.config.global_weight * self._bg_hist, *others])
        return t.hist / (t.hist + bg + 1e-6)

    def _ring(self, mask: np.ndarray) -> np.ndarray:
        return self._dilate(mask, self.config.ring_px) & ~self._dilate(mask, 1)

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
        seeds = {k: self._seed_region(rgb, prompts.objects[k]) for k in changed if prompts.objects[k].has_positive}
        # Background density: everything not seeded or tracked.
        claimed = np.zeros(size, bool)
        for k, t in enumerate(self._tracks):
            if k in seeds:
                claimed |= self._dilate(seeds[k], 1)
            elif t.mask is not None:
                claimed |= self._dilate(t.mask, 1)
        bg = self._density(idx, ~claimed)
        self._bg_hist = bg
        for k, region in seeds.items():
            self._tracks[k].hist = self._density(idx, region)
            self._tracks[k].ring_hist = np.maximum(self._density(idx, self._ring(region) & ~claimed), bg)
        # Refine within a thin band around the flood: pixels the flood missed (steep shading, edges)
        # join when their colour says so; look-alike regions beyond the band stay out.
        for k, region in list(seeds.items()):
            p = prompts.objects[k]
            pos = self._point_mask(size, [q for q in p.points if q.positive])
            neg = self._point_mask(size, [q for q in p.points if not q.positive])
            support = self._dilate(region, self.config.refine_px) & self._box_mask(p, size)
            for _ in range(2):
                # The flood region stays (it is where the clicks are); colour may add the band around it.
                cand = (((self._probability(k, idx) > self.config.min_probability) & support) | region | pos) & ~neg
                mask = self._carve_negatives(self._components_touching(cand, pos), neg)
                self._tracks[k].hist = self._density(idx, mask)
            seeds[k] = mask
        for k, region in seeds.items():
            t = self._tracks[k]
            t.ring_hist = np.maximum(self._density(idx, self._ring(region)), t.ring_hist * 0.5)
            t.anchor = self._lut(k)
            t.mask = region
            t.memory, t.memory_area, t.memory_age = region, int(region.sum()), 0
        return self._finish(rgb, idx, learn=False)

    def _box_mask(self, p: ObjectPrompt, size: tuple[int, int]) -> np.ndarray:
        if p.box is None:
            return np.ones(size, bool)
        u0, v0, u1, v1 = (int(x) for x in p.box)
        box = np.zeros(size, bool)
        box[v0:v1 + 1, u0:u1 + 1] = True
        return box

    def _seed_region(self, rgb: np.ndarray, p: ObjectPrompt) -> np.ndarray:
        """Flood regions of the positive clicks, kept off the negative clicks, within the box."""
        size = rgb.shape[:2]
        pos = [q for q in p.points if q.positive]
        neg = [q for q in p.points if not q.positive]
        region = np.zeros(size, bool)
        stop = self._point_mask(size, neg) if neg else None
        for q in pos:
            region |= self._flood(rgb, q.u, q.v, stop)
        region &= self._box_mask(p, size)
        if stop is not None and (region & stop).any():
            region = self._split(region, self._point_mask(size, pos), stop)
        return (region | self._point_mask(size, pos)) & ~self._point_mask(size, neg)

    def _split(self, region: np.ndarray, pos: np.ndarray, neg: np.ndarray) -> np.ndarray:
        """The part of ``region`` that a watershed on the image gives to the positive clicks, not the
        negative ones (the split follows the strongest edge between them)."""
        markers = np.zeros(region.shape, np.int32)
        markers[~region] = 3
        markers[pos & region] = 1
        markers[neg] = 2
        cv2.watershed(np.ascontiguousarray(self._feat), markers)
        return markers == 1

    def _flood(self, rgb: np.ndarray, u: float, v: float, stop: np.ndarray | None = None) -> np.ndarray:
        """Flood fill from (u, v) with the largest neighbour tolerance before the region suddenly balloons
        or reaches a ``stop`` pixel (a negative click).

        Smooth shading needs some tolerance; the fill grows with it until it covers the object and
        settles; a look-alike neighbour (same-coloured background) then shows up as a jump in area
        from one tolerance to the next, and the fill stops before it.
        """
        h, w = rgb.shape[:2]
        best, best_area, settled = np.zeros((h, w), bool), 0, False
        for tol in self.config.flood_tolerances:
            ff = np.zeros((h + 2, w + 2), np.uint8)
            tols = (tol, tol, tol * self.config.flood_value_factor)
            cv2.floodFill(self._feat, ff, (int(u), int(v)), 0, tols, tols,
                          8 | cv2.FLOODFILL_MASK_ONLY | (255 << 8))
            region = ff[1:-1, 1:-1] > 0
            area = int(region.sum())
            if stop is not None and (region & stop).any():
                # Never fill up to a negative click; if even the tightest fill reaches it, keep that
                # fill and let the caller split it between the clicks.
                return best if best_area > 0 else region
            if best_area > 0:
                if area > 0.6 * h * w:
                    break
                # Only once the fill has settled (the object's extent) does a jump mean a leak.
                if settled and area > self.config.flood_growth * best_area:
                    break
                # Not settled yet (steep shading), but ballooning into a large part of the image.
                if area > 3.0 * best_area and area > 0.05 * h * w:
                    break
                settled = settled or area <= 1.1 * best_area
            best, best_area = region, area
        return best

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
        rgbf = self._comparable(rgb)
        # Pixels whose colour did not change keep their label; changed pixels are classified again.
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
            if not t.mask.any():  # lost (left the view, hidden): look for it anywhere
                t.mask = self._reacquire((label == k) & ~like_bg)
            if t.mask.sum() < c.min_area_px * (self._width / 128.0) ** 2:
                t.mask = np.zeros_like(t.mask)
        return self._finish(rgb, idx, learn=True)

    def _reacquire(self, cand: np.ndarray) -> np.ndarray:
        """The largest object-coloured region that is not remembered background, if big enough."""
        n, labels, stats, _ = cv2.connectedComponentsWithStats(cand.astype(np.uint8), connectivity=8)
        if n <= 1:
            return np.zeros_like(cand)
        best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        if stats[best, cv2.CC_STAT_AREA] < self.config.reacquire_px * (self._width / 128.0) ** 2:
            return np.zeros_like(cand)
        return labels == best

    def _finish(self, rgb: np.ndarray, idx: np.ndarray, learn: bool) -> Masks:
        """Update colour models, occlusion memory and the per-pixel memories; package the masks."""
        c = self.config
        size = rgb.shape[:2]
        masks = np.zeros((len(OBJECTS), *size), bool)
        label = np.full(size, -1, np.int8)
        union_all = np.zeros(size, bool)
        for t in self._tracks:
            if t.prompt is not None and t.mask is not None:
                union_all |= t.mask
        for k, t in enumerate(self._tracks):
            if t.prompt is None or t.mask is None:
                continue
            masks[k] = t.mask
            label[t.mask] = k
            area = int(t.mask.sum())
            if learn and area > 0:
                # Learn only colours the prompt frame's model also accepts: no drift into an occluder.
                trusted = t.mask & (t.anchor[idx] > c.min_probability)
                if trusted.any():
                    t.hist = (1 - c.learn_rate) * t.hist + c.learn_rate * self._density(idx, trusted)
                t.ring_hist = (1 - c.bg_learn_rate) * t.ring_hist + c.bg_learn_rate * self._density(
                    idx, self._ring(t.mask) & ~union_all)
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
        rgbi = self._comparable(rgb)
        if self._bg_rgb is None:
            self._bg_rgb = rgbi.copy()
            self._bg_valid = outside.copy()
        else:
            self._bg_rgb[outside] = rgbi[outside]
            self._bg_valid |= outside
        self._prev_rgb, self._prev_label = rgbi, label
        scores = np.array([float(m.any()) for m in masks], np.float32)
        return Masks(masks, scores, masks.reshape(len(OBJECTS), -1).any(axis=1))
