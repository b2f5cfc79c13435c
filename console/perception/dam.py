"""The ``dam`` depth backend: transformers Depth Anything V2, preprocessed here (no torchvision, no PIL).

Preprocessing follows the V2 processor (keep aspect ratio, sides a multiple of 14, bicubic, ImageNet
mean/std) with the shorter side at ``input_size`` (518 as trained; 252 is ~4x faster). The output
(disparity-like, larger = nearer) is resized back to the frame and min-max normalised per frame, the
same signal as ``SimDepth``. torch and transformers are imported only when this backend is built.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from console.errors import UserError
from console.perception.depth import Depth, normalise
from console.perception.sam2 import IMAGENET_MEAN, IMAGENET_STD
from console.perception.segmenter import check_frame

MODEL_TYPES = ("depth_anything",)


@dataclass(frozen=True, kw_only=True)
class DamConfig:
    model: str = "depth-anything/Depth-Anything-V2-Small-hf"  # hub id or local folder
    input_size: int = 518  # px, shorter side of the network input (rounded to a multiple of 14)
    device: str = "auto"  # "auto" (CUDA with bfloat16 when present), "cpu", "cuda"
    threads: int = 0  # torch CPU threads; 0 leaves torch's setting


def input_shape(height: int, width: int, size: int, multiple: int = 14) -> tuple[int, int]:
    """Network input (h, w): shorter side ~``size``, aspect kept, both a multiple of ``multiple``."""
    scale = size / min(height, width)
    return (max(multiple, int(round(height * scale / multiple)) * multiple),
            max(multiple, int(round(width * scale / multiple)) * multiple))


class DamDepth(Depth):
    name = "dam"
    Config = DamConfig

    def __init__(self, config: DamConfig | None = None) -> None:
        import torch
        from transformers import DepthAnythingForDepthEstimation

        from console.perception.hf import load_pretrained, pick_device

        self.config = config or DamConfig()
        if self.config.input_size < 14:
            raise UserError(f"DAM input size must be at least 14 px, got {self.config.input_size}")
        if self.config.threads > 0:
            torch.set_num_threads(self.config.threads)
        self._torch = torch
        self.device, self.dtype = pick_device(self.config.device)
        model = load_pretrained(DepthAnythingForDepthEstimation, self.config.model, MODEL_TYPES, "Depth Anything")
        self.model = model.to(self.device, dtype=self.dtype).eval()
        self._mean = torch.tensor(IMAGENET_MEAN, device=self.device).view(1, 3, 1, 1)
        self._std = torch.tensor(IMAGENET_STD, device=self.device).view(1, 3, 1, 1)

    def preprocess(self, rgb: np.ndarray):
        torch = self._torch
        h, w = rgb.shape[:2]
        x = torch.from_numpy(np.ascontiguousarray(rgb)).to(self.device).permute(2, 0, 1)[None].float() / 255.0
        x = torch.nn.functional.interpolate(x, size=input_shape(h, w, self.config.input_size), mode="bicubic",
                                            align_corners=False, antialias=True)
        return ((x - self._mean) / self._std).to(self.dtype)

    def estimate(self, rgb: np.ndarray, truth_depth: np.ndarray | None = None) -> np.ndarray:
        torch = self._torch
        h, w = check_frame(rgb)
        with torch.inference_mode():
            pred = self.model(pixel_values=self.preprocess(rgb)).predicted_depth  # (1, h', w')
            pred = torch.nn.functional.interpolate(pred[:, None].float(), size=(h, w), mode="bilinear",
                                                   align_corners=False)[0, 0]
        return normalise(pred.cpu().numpy())
