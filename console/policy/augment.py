"""Training-time augmentation of the object images: the ways online masks and depth differ from a demo's.

The demos' masks come from one segmenter on one simulated camera; online the masks come from the
builtin segmenter or SAM2, with other edges, flicker, holes where a highlight or an occluder was, a
pixel or two of offset, and depth from Depth Anything with its own scale. Each augmentation below
imitates one of these on the network-resolution images (N, ..., S, S) of masked depth (or binary
masks for ``no_dam``), independently per sample, frame and object:

- edges: the mask boundary moves by a random fraction of a pixel, out (dilation, the new ring takes
  its neighbours' depth) or in (erosion). A fraction, because after the area resize to network size an
  edge that moved a sub-pixel distance changes the boundary pixels' values by that fraction.
- holes: a small square patch centred on a random pixel of the object is dropped (set to 0).
- shifts: the whole object image moves by a few whole pixels (zero-filled), each object on its own.
- depth noise (masked depth only): x * (1 + scale noise per image) + per-pixel additive noise inside
  the object, kept in [DEPTH_FLOOR, 1]; background (0) stays 0.

Only the inputs are augmented (targets stay clean). Random numbers come from the caller's generator,
so a seed gives the same augmentation; an augmentation whose strength is 0 draws nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

DEPTH_FLOOR = 1e-3  # an object pixel keeps a positive value under depth noise (it stays in the mask)


@dataclass(frozen=True)
class Augmentation:
    """Strengths (0 = off); pixels are at network resolution."""

    edge_px: float = 0.0  # the boundary moves by U(-edge_px, edge_px) px, at most 1
    hole_prob: float = 0.0  # probability per object image of one dropped patch
    hole_px: int = 2  # side of the patch
    shift_px: int = 0  # whole-pixel offset in each axis, uniform in [-shift_px, shift_px]
    depth_scale: float = 0.0  # std of the per-image multiplicative factor (masked depth only)
    depth_noise: float = 0.0  # std of the per-pixel additive noise (masked depth only)

    def __post_init__(self):
        if not 0.0 <= self.edge_px <= 1.0:
            raise ValueError(f"edge_px must be in [0, 1], got {self.edge_px}")
        if not 0.0 <= self.hole_prob <= 1.0:
            raise ValueError(f"hole_prob must be in [0, 1], got {self.hole_prob}")
        if self.hole_px < 1 or self.shift_px < 0 or self.depth_scale < 0 or self.depth_noise < 0:
            raise ValueError("hole_px must be >= 1; shift_px, depth_scale and depth_noise >= 0")

    @property
    def off(self) -> bool:
        return not (self.edge_px or self.hole_prob or self.shift_px or self.depth_scale or self.depth_noise)


def _uniform(n: int, gen: torch.Generator) -> torch.Tensor:
    return torch.rand(n, generator=gen)


def move_edges(x: torch.Tensor, edge_px: float, gen: torch.Generator) -> torch.Tensor:
    """x (N, S, S) >= 0: each image's boundary moved by a fraction a ~ U(-edge_px, edge_px) of a pixel."""
    if edge_px <= 0:
        return x
    mask = (x > 0).float()
    grown = F.max_pool2d(x[:, None], 3, 1, 1)[:, 0]  # the ring outside takes its brightest neighbour
    kept = 1.0 - F.max_pool2d(1.0 - mask[:, None], 3, 1, 1)[:, 0]  # erosion (the image border does not erode)
    dilated = torch.where(mask > 0, x, grown)
    eroded = x * kept
    a = (2.0 * _uniform(len(x), gen) - 1.0) * edge_px
    a = a[:, None, None]
    return torch.where(a >= 0, x + a * (dilated - x), x + (-a) * (eroded - x))


def drop_holes(x: torch.Tensor, prob: float, side: int, gen: torch.Generator) -> torch.Tensor:
    """x (N, S, S): with probability ``prob`` per image, a side x side patch around a random object
    pixel is set to 0 (only object pixels change)."""
    if prob <= 0:
        return x
    n, h, w = x.shape
    score = torch.rand((n, h * w), generator=gen) * (x.reshape(n, -1) > 0)
    centre = score.argmax(1)  # a random object pixel (an empty image gets a patch on nothing)
    apply = _uniform(n, gen) < prob
    rc, cc = (centre // w)[:, None, None], (centre % w)[:, None, None]
    rows = torch.arange(h)[None, :, None]
    cols = torch.arange(w)[None, None, :]
    lo, hi = (side - 1) // 2, side // 2
    patch = (rows >= rc - lo) & (rows <= rc + hi) & (cols >= cc - lo) & (cols <= cc + hi)
    return torch.where(patch & apply[:, None, None], torch.zeros_like(x), x)


def shift_objects(x: torch.Tensor, shift_px: int, gen: torch.Generator) -> torch.Tensor:
    """x (N, S, S): each image moved by (dy, dx), each uniform in [-shift_px, shift_px], zero-filled."""
    if shift_px <= 0:
        return x
    n, h, w = x.shape
    s = shift_px
    dy = torch.randint(-s, s + 1, (n,), generator=gen)
    dx = torch.randint(-s, s + 1, (n,), generator=gen)
    padded = F.pad(x, (s, s, s, s))
    out = torch.zeros_like(x)
    for oy in range(-s, s + 1):
        for ox in range(-s, s + 1):
            sel = ((dy == oy) & (dx == ox))[:, None, None]
            moved = padded[:, s - oy : s - oy + h, s - ox : s - ox + w]  # out[r, c] = x[r - oy, c - ox]
            out = torch.where(sel, moved, out)
    return out


def depth_noise(x: torch.Tensor, scale_std: float, noise_std: float, gen: torch.Generator) -> torch.Tensor:
    """x (N, S, S) masked depth: object pixels x * (1 + e) + d (e per image, d per pixel), in
    [DEPTH_FLOOR, 1]; background stays exactly 0."""
    if scale_std <= 0 and noise_std <= 0:
        return x
    n = len(x)
    out = x
    if scale_std > 0:
        out = out * (1.0 + scale_std * torch.randn((n, 1, 1), generator=gen))
    if noise_std > 0:
        out = out + noise_std * torch.randn(x.shape, generator=gen)
    return torch.where(x > 0, out.clamp(DEPTH_FLOOR, 1.0), torch.zeros_like(x))


def augment_images(images: torch.Tensor, aug: Augmentation, gen: torch.Generator,
                   masked_depth: bool = True) -> torch.Tensor:
    """images (..., 1, S, S) in [0, 1], one object per image -> the same shape, augmented per image.

    ``masked_depth=False`` (binary masks, ``no_dam``) skips the depth noise.
    """
    if aug.off:
        return images
    if images.shape[-3] != 1:
        raise ValueError(f"augmentation needs one-channel object images, got {tuple(images.shape)}")
    shape = images.shape
    x = images.reshape(-1, shape[-2], shape[-1])
    x = move_edges(x, aug.edge_px, gen)
    x = drop_holes(x, aug.hole_prob, aug.hole_px, gen)
    x = shift_objects(x, aug.shift_px, gen)
    if masked_depth:
        x = depth_noise(x, aug.depth_scale, aug.depth_noise, gen)
    return x.clamp(0.0, 1.0).reshape(shape)
