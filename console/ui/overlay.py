"""Compose the camera image the operator sees: RGB, masks, depth, prompts and keypoints in one image.

One JPEG per frame is far cheaper to send than stacked RGBA layers (notes/viser.md). Pure function
of its inputs so it can be tested and benchmarked without a browser.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from console.robot.state import OBJECTS

OBJECT_COLORS: dict[str, tuple[int, int, int]] = {"sock": (70, 110, 255), "foot": (255, 170, 60)}
"""One colour per object everywhere (RGB): masks, legends, plots."""
POSITIVE = (60, 220, 90)
NEGATIVE = (235, 60, 60)
KEYPOINT_NOW = (40, 120, 255)  # blue: current attention (the paper's convention)
KEYPOINT_NEXT = (255, 40, 40)  # red: predicted next


@dataclass(frozen=True)
class OverlayOptions:
    rgb: bool = True
    masks: tuple[str, ...] = OBJECTS  # objects whose mask is drawn
    depth: bool = False  # TURBO colormap of the depth signal
    masked_depth: bool = False  # depth only inside the masks
    prompts: bool = True
    keypoints: bool = True
    scale: int = 2  # display pixels per camera pixel (integer keeps clicks pixel-exact)


def compose(
    rgb: np.ndarray,
    masks: np.ndarray | None,
    depth: np.ndarray | None,
    prompts: dict,
    keypoints_now: np.ndarray | None,
    keypoints_next: np.ndarray | None,
    options: OverlayOptions,
) -> np.ndarray:
    """(H*scale, W*scale, 3) uint8. Prompts are camera pixels; keypoints are x, y in [0, 1]."""
    h, w = rgb.shape[:2]
    img = rgb.copy() if options.rgb else np.zeros_like(rgb)
    if depth is not None and (options.depth or options.masked_depth):
        turbo = cv2.applyColorMap((np.clip(depth, 0, 1) * 255).astype(np.uint8), cv2.COLORMAP_TURBO)[..., ::-1]
        if options.masked_depth and masks is not None:
            inside = masks.any(axis=0)
            img = np.where(inside[..., None], turbo, img // 4)
        else:
            img = cv2.addWeighted(img, 0.35, turbo, 0.65, 0)
    if masks is not None and not options.masked_depth:
        for i, obj in enumerate(OBJECTS):
            if obj in options.masks and masks[i].any():
                colour = np.array(OBJECT_COLORS[obj], np.uint16)
                m = masks[i]
                img[m] = ((img[m].astype(np.uint16) + colour) // 2).astype(np.uint8)
    s = max(1, int(options.scale))
    if s > 1:
        img = cv2.resize(img, (w * s, h * s), interpolation=cv2.INTER_NEAREST)
    img = np.ascontiguousarray(img)
    if masks is not None and not options.masked_depth:
        for i, obj in enumerate(OBJECTS):
            if obj in options.masks and masks[i].any():
                m = cv2.resize(masks[i].astype(np.uint8), (w * s, h * s), interpolation=cv2.INTER_NEAREST)
                contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
                cv2.drawContours(img, contours, -1, OBJECT_COLORS[obj], 1)
    if options.keypoints:
        for pts, colour in ((keypoints_now, KEYPOINT_NOW), (keypoints_next, KEYPOINT_NEXT)):
            if pts is None:
                continue
            for x, y, *_ in np.asarray(pts).reshape(-1, 3):
                cv2.circle(img, (int(x * (w - 1) * s + s / 2), int(y * (h - 1) * s + s / 2)), 3, colour, -1)
    if options.prompts:
        for obj, points in prompts.items():
            for u, v, label in points:
                c = (int(u * s), int(v * s))
                colour = POSITIVE if label else NEGATIVE
                cv2.drawMarker(img, c, colour, cv2.MARKER_CROSS if label else cv2.MARKER_TILTED_CROSS, 9, 2)
                cv2.circle(img, c, 6, OBJECT_COLORS.get(obj, (255, 255, 255)), 1)
    return img
