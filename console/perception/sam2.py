"""The ``sam2`` segmenter: transformers ``Sam2VideoModel`` streamed frame by frame (notes/perception.md §2).

No torchvision and no processor: frames are resized and normalised here. One inference session per
tracking episode (from a prompt with new objects, or after a reset), frames numbered by the session
from the first prompted frame (t = 0), every object clicked on a frame added in one assignment, an
explicit ``frame_idx`` on every call, and old frames and outputs pruned after every call so memory
stays flat over hours of streaming. torch and transformers are imported only when this backend is built.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from console.perception.prompts import ObjectPrompt, PromptSet
from console.perception.segmenter import Masks, Segmenter, check_frame, check_prompts
from console.robot.state import OBJECTS, SceneTruth

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
MODEL_TYPES = ("sam2_video",)


@dataclass(frozen=True, kw_only=True)
class Sam2Config:
    model: str = "facebook/sam2.1-hiera-tiny"  # hub id or local folder (config.json + model.safetensors)
    device: str = "auto"  # "auto" (CUDA with bfloat16 when present), "cpu", "cuda", "cuda:1"
    keep_last: int = 16  # non-conditioning outputs kept per object (the model reads the last 6 and 15)
    threads: int = 0  # torch CPU threads; 0 leaves torch's setting


def prune_session(session, t: int, keep_last: int) -> None:
    """Drop stored frames before ``t`` and tracking outputs older than ``t - keep_last``.

    Prompted (conditioning) outputs stay: the model attends to them for the rest of the episode.
    """
    for k in [k for k in session.processed_frames or {} if k < t]:
        del session.processed_frames[k]
    for obj_idx, outputs in session.output_dict_per_obj.items():
        non_cond = outputs["non_cond_frame_outputs"]
        for k in [k for k in non_cond if k < t - keep_last]:
            del non_cond[k]
        tracked = session.frames_tracked_per_obj[obj_idx]
        for k in [k for k in tracked if k < t - keep_last]:
            del tracked[k]


class Sam2Segmenter(Segmenter):
    name = "sam2"
    Config = Sam2Config
    # Object ids inside the session: 1-based position in OBJECTS (sock 1, foot 2).
    OBJ_IDS: ClassVar[dict[str, int]] = {o: i + 1 for i, o in enumerate(OBJECTS)}

    def __init__(self, config: Sam2Config | None = None) -> None:
        import torch
        from transformers import Sam2VideoModel

        from console.perception.hf import load_pretrained, pick_device

        self.config = config or Sam2Config()
        if self.config.threads > 0:
            torch.set_num_threads(self.config.threads)
        self._torch = torch
        self.device, self.dtype = pick_device(self.config.device)
        model = load_pretrained(Sam2VideoModel, self.config.model, MODEL_TYPES, "SAM2 video")
        self.model = model.to(self.device, dtype=self.dtype).eval()
        self.image_size = int(self.model.config.image_size)
        self._mean = torch.tensor(IMAGENET_MEAN, device=self.device).view(3, 1, 1)
        self._std = torch.tensor(IMAGENET_STD, device=self.device).view(3, 1, 1)
        self.session = None
        self.t = 0  # session frame index of the next frame
        self._prompts: dict[str, ObjectPrompt] = {}  # what the session was given, per object

    # ---- helpers -------------------------------------------------------------------------------
    def _new_session(self, size: tuple[int, int]) -> None:
        from transformers.models.sam2_video.modeling_sam2_video import Sam2VideoInferenceSession

        dev = str(self.device)
        self.session = Sam2VideoInferenceSession(
            video_height=size[0], video_width=size[1], inference_device=dev, inference_state_device=dev,
            video_storage_device=dev, dtype=self.dtype)
        self.t = 0
        self._prompts = {}

    def preprocess(self, frame_rgb: np.ndarray):
        """(H, W, 3) uint8 -> (3, S, S) normalised tensor on the model's device, as the processor does."""
        torch = self._torch
        s = self.image_size
        x = torch.from_numpy(np.ascontiguousarray(frame_rgb)).to(self.device).permute(2, 0, 1)[None].float()
        if x.shape[-2:] != (s, s):
            x = torch.nn.functional.interpolate(x, size=(s, s), mode="bilinear", align_corners=False,
                                                antialias=True).round().clamp(0, 255)
        x = (x[0] / 255.0 - self._mean) / self._std
        return x.to(self.dtype)

    def _add_points(self, prompt: ObjectPrompt, size: tuple[int, int]) -> int:
        torch = self._torch
        h, w = size
        s = self.image_size
        obj_id = self.OBJ_IDS[prompt.obj]
        idx = self.session.obj_id_to_idx(obj_id)
        coords = [[p.u * s / w, p.v * s / h] for p in prompt.points]
        labels = [1 if p.positive else 0 for p in prompt.points]
        if prompt.box is not None:  # SAM convention: a box is two corner points labelled 2 and 3
            u0, v0, u1, v1 = prompt.box
            coords = [[u0 * s / w, v0 * s / h], [u1 * s / w, v1 * s / h], *coords]
            labels = [2, 3, *labels]
        inputs = {"point_coords": torch.tensor([[coords]], dtype=torch.float32),
                  "point_labels": torch.tensor([[labels]], dtype=torch.int32)}
        self.session.add_point_inputs(idx, self.t, inputs)
        self.session.remove_mask_inputs(idx, self.t)
        self._prompts[prompt.obj] = prompt
        return obj_id

    def _run(self, frame_rgb: np.ndarray, size: tuple[int, int]) -> Masks:
        torch = self._torch
        pixels = self.preprocess(frame_rgb)
        t = self.t
        with torch.inference_mode():
            out = self.model(inference_session=self.session, frame=pixels, frame_idx=t)
        prune_session(self.session, t, self.config.keep_last)
        self.t = t + 1
        logits = torch.nn.functional.interpolate(out.pred_masks.float(), size=size, mode="bilinear",
                                                 align_corners=False)[:, 0]
        pred = (logits > 0).cpu().numpy()
        obj_scores = torch.sigmoid(out.object_score_logits.float().reshape(-1)).cpu().numpy()
        masks = np.zeros((len(OBJECTS), *size), bool)
        scores = np.zeros(len(OBJECTS), np.float32)
        for row, obj_id in enumerate(out.object_ids):
            masks[obj_id - 1] = pred[row]
            scores[obj_id - 1] = obj_scores[row]
        visible = masks.reshape(len(OBJECTS), -1).any(axis=1) & (scores > 0.5)
        return Masks(masks, scores, visible)

    # ---- Segmenter -----------------------------------------------------------------------------
    def set_prompts(self, frame_rgb: np.ndarray, prompts: PromptSet, truth: SceneTruth | None = None) -> Masks:
        size = check_frame(frame_rgb)
        check_prompts(prompts, size)
        wanted = {p.obj: p for p in prompts.objects if p.has_positive}
        if not wanted:
            self.reset()
            return Masks.empty(*size)
        same_size = self.session is not None and (self.session.video_height, self.session.video_width) == size
        dropped = set(self._prompts) - set(wanted)
        if not same_size or dropped:
            # No per-object removal in a session: start a new tracking episode on this frame.
            self._new_session(size)
        changed = [p for o, p in wanted.items() if self._prompts.get(o) != p]
        # Every object clicked on this frame goes in in one assignment (pitfall: separate adds are lost).
        self.session.obj_with_new_inputs = [self._add_points(p, size) for p in changed]
        return self._run(frame_rgb, size)

    def track(self, frame_rgb: np.ndarray, truth: SceneTruth | None = None) -> Masks:
        size = check_frame(frame_rgb)
        if self.session is None or not self._prompts:
            return Masks.empty(*size)  # never call the model before a click (it would shift indices)
        if (self.session.video_height, self.session.video_width) != size:
            self.reset()
            return Masks.empty(*size)
        return self._run(frame_rgb, size)

    def reset(self) -> None:
        self.session = None
        self.t = 0
        self._prompts = {}
