"""The paper's policy network, one control step at a time (its configuration: ``console.policy.config``).

Per step t: each object's masked depth image goes through its own attention encoder; a depth-aware
spatial softmax turns the position logits into k keypoints (x, y, z); torque and tactile pass through
SK attention; bottom LSTMs per modality (keypoints, angles, torques, tactile) under a union LSTM carry
the state; heads predict the next keypoints, angles, torques and tactile; per-object decoders draw the
next image from heatmaps of the predicted keypoints times the current features. All inputs and
targets are in [0, 1] (see ``console.policy.data``). The same ``step`` serves training (over a window
of steps) and the online runner, so the two cannot drift apart.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor, nn

from console.policy.config import PolicyConfig
from console.policy.layers import (
    DepthSpatialSoftmax,
    FlatLSTM,
    HeatmapImageDecoder,
    HierarchicalLSTM,
    ObjectAttentionEncoder,
    SKVector,
    lrelu,
)


class StepInput(NamedTuple):
    """One step of normalised inputs."""

    images: Tensor  # (B, O, C, H, W) in [0, 1]: masked depth per object (mask for no_dam, RGB for no_sam_dam)
    angle: Tensor  # (B, J)
    torque: Tensor  # (B, torque_dim)
    tactile: Tensor  # (B, tactile_dim)


class StepOutput(NamedTuple):
    """Predictions for t + 1 made at step t, plus what the encoders saw at t."""

    images: Tensor  # (B, O, C, H, W) next image per object
    angle: Tensor  # (B, J)
    torque: Tensor  # (B, torque_dim)
    tactile: Tensor  # (B, tactile_dim)
    enc_pts: Tensor  # (B, O, k, 3) keypoints of the current images
    dec_pts: Tensor  # (B, O, k, 3) predicted keypoints of the next images
    state: tuple  # recurrent state: tuple of (h, c) pairs
    attention: Tensor  # (B, O, k, S, S) attention maps of the current images


class PolicyModel(nn.Module):
    """The network; ``step`` is the only forward pass."""

    def __init__(self, config: PolicyConfig):
        super().__init__()
        self.config = cfg = config
        o, c, k = cfg.num_objects, cfg.image_channels, cfg.keypoints
        self.encoders = nn.ModuleList(ObjectAttentionEncoder(c, cfg.channels, k) for _ in range(o))
        self.decoders = nn.ModuleList(
            HeatmapImageDecoder(c, cfg.channels, k, cfg.heatmap_sigma2) for _ in range(o)
        )
        self.softmax = DepthSpatialSoftmax(cfg.temperature)
        self.use_sk = cfg.variant != "no_sknet"
        if self.use_sk:
            self.sk_torque = SKVector(cfg.torque_dim, cfg.torque_groups, cfg.sk_mid, cfg.sk_kernels)
            self.sk_tactile = SKVector(cfg.tactile_dim, 1, cfg.sk_mid, cfg.sk_kernels)
        dims = (cfg.keypoint_dim, cfg.joint_dim, cfg.torque_dim, cfg.tactile_dim)
        if cfg.variant == "no_hlstm":
            self.lstm: nn.Module = FlatLSTM(dims, cfg.flat_hidden)
            head_in = cfg.flat_hidden
        else:
            self.lstm = HierarchicalLSTM(dims, cfg.hidden, cfg.union_hidden)
            head_in = cfg.hidden
        self.heads = nn.ModuleList(nn.Sequential(nn.Linear(head_in, d), lrelu()) for d in dims)
        self._init_weights()

    def _init_weights(self) -> None:
        """Xavier weights, orthogonal recurrent weights, zero biases; SK projections stay zero."""
        for name, p in self.named_parameters():
            if "project" in name:
                continue
            if "bias" in name:
                nn.init.zeros_(p)
            elif "weight_hh" in name:
                for chunk in p.data.chunk(4, 0):
                    nn.init.orthogonal_(chunk)
            elif p.dim() >= 2:
                nn.init.xavier_uniform_(p)

    def zero_state(self, batch: int) -> tuple:
        return self.lstm.zero_state(batch)

    def encode(self, images: Tensor, with_features: bool = True) -> tuple[Tensor, list[Tensor], Tensor]:
        """images (B, O, C, H, W) -> keypoints (B, O, k, 3), features per object, attention (B, O, k, S, S)."""
        z_from_image = self.config.variant != "no_sam_dam"
        pts, feats, atts = [], [], []
        for o, enc in enumerate(self.encoders):
            img = images[:, o]
            p, a = self.softmax(enc.position(img), img[:, 0] if z_from_image else None)
            pts.append(p)
            atts.append(a)
            if with_features:
                feats.append(enc.features(img))
        return torch.stack(pts, 1), feats, torch.stack(atts, 1)

    def step(self, x: StepInput, state: tuple | None = None, decode_images: bool = True) -> StepOutput:
        """One control step: inputs at t (normalised) -> predictions for t + 1.

        ``decode_images=False`` (the online runner) skips the feature stacks and image decoders, about
        two thirds of the compute: nothing else depends on them, so angles, keypoints and state are the
        same; ``images`` is then an empty tensor.
        """
        enc_pts, feats, att = self.encode(x.images, with_features=decode_images)
        b = enc_pts.shape[0]
        torque, tactile = x.torque, x.tactile
        if self.use_sk:
            torque, _ = self.sk_torque(torque)
            tactile, _ = self.sk_tactile(tactile)
        hs, state = self.lstm([enc_pts.reshape(b, -1), x.angle, torque, tactile], state)
        kp, angle, torque_next, tactile_next = (head(h) for head, h in zip(self.heads, hs, strict=True))
        cfg = self.config
        dec_pts = kp.view(b, cfg.num_objects, cfg.keypoints, 3)
        if decode_images:
            images = torch.stack([dec(f, dec_pts[:, o, :, :2])
                                  for o, (dec, f) in enumerate(zip(self.decoders, feats, strict=True))], 1)
        else:
            images = enc_pts.new_zeros(0)
        return StepOutput(images, angle, torque_next, tactile_next, enc_pts, dec_pts, state, att)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def detach_state(state: tuple) -> tuple:
    """Cut the graph between truncated-BPTT windows; the values carry on."""
    return tuple((h.detach(), c.detach()) for h, c in state)
