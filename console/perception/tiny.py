"""Tiny random-weight SAM2 and Depth Anything models (notes/perception.md §4), saved as model folders.

For tests and benchmarks: they exercise the production loading and streaming code offline, in
seconds, without downloading weights. ``real_size_*`` build the real architectures (sam2.1-hiera-tiny,
Depth-Anything-V2-Small) with random weights, for timing on a GPU machine.
"""

from __future__ import annotations

from pathlib import Path


def tiny_sam2_config(image_size: int = 128):
    from transformers import (
        Sam2HieraDetConfig,
        Sam2VideoConfig,
        Sam2VideoMaskDecoderConfig,
        Sam2VideoPromptEncoderConfig,
        Sam2VisionConfig,
    )

    s = image_size
    if s % 32:
        raise ValueError(f"tiny SAM2 image size must be a multiple of 32, got {s}")
    backbone = Sam2HieraDetConfig(
        hidden_size=16, embed_dim_per_stage=[16, 32, 64, 128], num_attention_heads_per_stage=[1, 1, 2, 2],
        blocks_per_stage=[1, 1, 2, 1], global_attention_blocks=[3], window_size_per_stage=[8, 4, 8, 4],
        image_size=[s, s])
    vision = Sam2VisionConfig(backbone_config=backbone, backbone_channel_list=[128, 64, 32, 16],
                              backbone_feature_sizes=[[s // 4, s // 4], [s // 8, s // 8], [s // 16, s // 16]],
                              fpn_hidden_size=128)
    prompt = Sam2VideoPromptEncoderConfig(hidden_size=128, image_size=s, patch_size=16, mask_input_channels=8)
    decoder = Sam2VideoMaskDecoderConfig(hidden_size=128, mlp_dim=128, num_hidden_layers=2,
                                         num_attention_heads=2, iou_head_hidden_dim=32)
    return Sam2VideoConfig(
        vision_config=vision, prompt_encoder_config=prompt, mask_decoder_config=decoder, image_size=s,
        memory_attention_hidden_size=128, memory_attention_num_layers=1,
        memory_attention_feed_forward_hidden_size=128, memory_attention_rope_feat_sizes=[s // 16, s // 16],
        memory_encoder_hidden_size=128, memory_encoder_output_channels=64, mask_downsampler_embed_dim=128,
        memory_fuser_embed_dim=128, memory_fuser_intermediate_dim=128, memory_fuser_num_layers=1)


def tiny_dam_config():
    from transformers import DepthAnythingConfig, Dinov2Config

    backbone = Dinov2Config(image_size=518, patch_size=14, hidden_size=32, num_hidden_layers=4,
                            num_attention_heads=2, intermediate_size=64, out_indices=[1, 2, 3, 4],
                            reshape_hidden_states=False)
    return DepthAnythingConfig(backbone_config=backbone, reassemble_hidden_size=32, patch_size=14,
                               neck_hidden_sizes=[8, 16, 32, 64], fusion_hidden_size=16, head_hidden_size=8,
                               depth_estimation_type="relative")


def real_size_sam2_config(image_size: int = 1024):
    """sam2.1-hiera-tiny's architecture (the library's default config), at ``image_size``."""
    from transformers import Sam2VideoConfig

    cfg = Sam2VideoConfig()
    if image_size != cfg.image_size:
        s = image_size
        cfg.image_size = s
        cfg.vision_config.backbone_config.image_size = [s, s]
        cfg.vision_config.backbone_feature_sizes = [[s // 4, s // 4], [s // 8, s // 8], [s // 16, s // 16]]
        cfg.prompt_encoder_config.image_size = s
        cfg.memory_attention_rope_feat_sizes = [s // 16, s // 16]
    return cfg


def real_size_dam_config():
    """Depth-Anything-V2-Small's architecture (ViT-S/14 DINOv2 backbone)."""
    from transformers import DepthAnythingConfig, Dinov2Config

    backbone = Dinov2Config(image_size=518, patch_size=14, hidden_size=384, num_hidden_layers=12,
                            num_attention_heads=6, mlp_ratio=4, out_indices=[3, 6, 9, 12],
                            reshape_hidden_states=False, layerscale_value=1.0)
    return DepthAnythingConfig(backbone_config=backbone, reassemble_hidden_size=384, patch_size=14,
                               neck_hidden_sizes=[48, 96, 192, 384], fusion_hidden_size=64, head_hidden_size=32,
                               depth_estimation_type="relative")


def save_model(kind: str, config, folder: str | Path, seed: int = 0) -> Path:
    """Random weights for ``config`` (kind "sam2" or "dam") saved with ``save_pretrained`` into ``folder``."""
    import torch
    from transformers import DepthAnythingForDepthEstimation, Sam2VideoModel
    from transformers.utils import logging as hf_logging

    hf_logging.disable_progress_bar()
    cls = {"sam2": Sam2VideoModel, "dam": DepthAnythingForDepthEstimation}[kind]
    torch.manual_seed(seed)
    folder = Path(folder)
    cls(config).eval().save_pretrained(folder)
    return folder


def save_tiny_sam2(folder: str | Path, image_size: int = 128) -> Path:
    return save_model("sam2", tiny_sam2_config(image_size), folder)


def save_tiny_dam(folder: str | Path) -> Path:
    return save_model("dam", tiny_dam_config(), folder)
