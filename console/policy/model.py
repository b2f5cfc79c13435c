"""The paper's policy network, one control step at a time (its configuration: ``console.policy.config``).

Per step t: each object's masked depth image goes through its own attention encoder; a depth-aware
spatial softmax turns the position logits into k keypoints (x, y, z); torque and tactile pass through
SK attention; bottom LSTMs per modality (keypoints, angles, torques, tactile) under a union LSTM carry
the state; heads predict the next keypoints, angles, torques and tactile; per-object decoders draw the
next image from heatmaps of the predicted keypoints times the current features. All inputs and
targets are in [0, 1] (see ``console.policy.data``). ``step`` serves the runner and ``forward_window``
training; both are built from the same layer calls and tested to agree.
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
    mask_centroid,
)


class StepInput(NamedTuple):
    """One step of normalised inputs."""

    images: Tensor  # (B, O, C, H, W) in [0, 1]: masked depth per object (mask for no_dam, RGB for no_sam_dam)
    angle: Tensor  # (B, J)
    torque: Tensor  # (B, torque_dim)
    tactile: Tensor  # (B, tactile_dim)
    clock: Tensor | None = None  # (B, 1) ``PolicyModel.clock`` of the tick, with PolicyConfig.clock_ticks


class StepOutput(NamedTuple):
    """Predictions for t + 1 made at step t, plus what the encoders saw at t."""

    images: Tensor  # (B, O, C, H, W) next image per object
    angle: Tensor  # (B, J)
    torque: Tensor  # (B, torque_dim)
    tactile: Tensor  # (B, tactile_dim)
    enc_pts: Tensor  # (B, O, k', 3) keypoints of the current images (k' = k, + 1 with mask_centroid)
    dec_pts: Tensor  # (B, O, k', 3) predicted keypoints of the next images
    state: tuple  # recurrent state: tuple of (h, c) pairs
    attention: Tensor  # (B, O, k, S, S) attention maps of the current images


class PolicyModel(nn.Module):
    """The network: ``step`` (one tick, online) and ``forward_window`` (training) share every layer and agree."""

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
        dims = (cfg.keypoint_dim, cfg.angle_input_dim, cfg.torque_dim, cfg.tactile_dim)
        if cfg.variant == "no_hlstm":
            self.lstm: nn.Module = FlatLSTM(dims, cfg.flat_hidden)
            head_in = cfg.flat_hidden
        else:
            self.lstm = HierarchicalLSTM(dims, cfg.hidden, cfg.union_hidden)
            head_in = cfg.hidden
        outs = (cfg.keypoint_dim, cfg.angle_out_dim, cfg.torque_dim, cfg.tactile_dim)
        self.heads = nn.ModuleList(nn.Sequential(nn.Linear(head_in, d), lrelu()) for d in outs)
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

    def clock(self, ticks: Tensor) -> Tensor:
        """Ticks since the run started (...) -> the clock input (..., 1) in [0, 1] (PolicyConfig.clock_ticks)."""
        n = self.config.clock_ticks
        return (ticks.clamp(max=n).to(torch.float32) / n).unsqueeze(-1)

    def _angle_input(self, angle: Tensor, clock: Tensor | None) -> Tensor:
        if not self.config.clock_ticks:
            return angle
        if clock is None:
            raise ValueError("this network reads a clock (clock_ticks): the step needs StepInput.clock")
        return torch.cat((angle, clock), -1)

    def attend(self, images: Tensor) -> tuple[Tensor, Tensor]:
        """images (N, O, C, H, W) -> keypoints (N, O, k', 3), attention maps (N, O, k, S, S); k' = k, plus
        the mask's centre with ``mask_centroid``."""
        z_from_image = self.config.variant != "no_sam_dam"
        pts, atts = [], []
        for o, enc in enumerate(self.encoders):
            img = images[:, o]
            p, a = self.softmax(enc.position(img), img[:, 0] if z_from_image else None)
            if self.config.mask_centroid:
                p = torch.cat((p, mask_centroid(img[:, 0])), 1)
            pts.append(p)
            atts.append(a)
        return torch.stack(pts, 1), torch.stack(atts, 1)

    def features(self, images: Tensor) -> list[Tensor]:
        """images (N, O, C, H, W) -> one (N, k, S, S) feature map per object, for the decoders."""
        return [enc.features(images[:, o]) for o, enc in enumerate(self.encoders)]

    def somatosensory(self, torque: Tensor, tactile: Tensor) -> tuple[Tensor, Tensor]:
        """SK attention on (N, 14) torques and (N, Ds) tactile (identity for no_sknet)."""
        if not self.use_sk:
            return torque, tactile
        return self.sk_torque(torque)[0], self.sk_tactile(tactile)[0]

    def predict(self, hs: list[Tensor]) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Bottom hidden states (N, hidden) per modality -> next keypoints (N, O, k', 3), angle, torque, tactile."""
        kp, angle, torque, tactile = (head(h) for head, h in zip(self.heads, hs, strict=True))
        cfg = self.config
        return kp.view(-1, cfg.num_objects, cfg.points_per_object, 3), angle, torque, tactile

    def decode(self, feats: list[Tensor], dec_pts: Tensor) -> Tensor:
        """Features per object (N, k, S, S) and predicted keypoints (N, O, k, 3) -> next images (N, O, C, H, W)."""
        k = self.config.keypoints  # the learned ones: the mask's centre has no feature map
        return torch.stack([dec(f, dec_pts[:, o, :k, :2])
                            for o, (dec, f) in enumerate(zip(self.decoders, feats, strict=True))], 1)

    def step(self, x: StepInput, state: tuple | None = None, decode_images: bool = True) -> StepOutput:
        """One control step: inputs at t (normalised) -> predictions for t + 1.

        ``decode_images=False`` (the online runner) skips the feature stacks and image decoders, about
        two thirds of the compute: nothing else depends on them, so angles, keypoints and state are the
        same; ``images`` is then an empty tensor.
        """
        enc_pts, att = self.attend(x.images)
        b = enc_pts.shape[0]
        torque, tactile = self.somatosensory(x.torque, x.tactile)
        hs, state = self.lstm([enc_pts.reshape(b, -1), self._angle_input(x.angle, x.clock), torque, tactile], state)
        dec_pts, angle, torque_next, tactile_next = self.predict(hs)
        images = self.decode(self.features(x.images), dec_pts) if decode_images else enc_pts.new_zeros(0)
        return StepOutput(images, angle, torque_next, tactile_next, enc_pts, dec_pts, state, att)

    def forward_window(self, inputs: dict, t0: int, t1: int, state: tuple | None = None):
        """Teacher-forced steps t0 .. t1-1, numerically the same as calling ``step`` for each.

        inputs: name -> (B, T, ...) for images, angle, torque, tactile; step t's clock is ``clock(t)``. Only the
        LSTM runs step by step; the convolutions, SK blocks, heads and decoders run once on the whole window (B * W
        frames), which is what makes CPU training affordable. Returns predictions name -> (B, W, ...)
        (images, angle, torque, tactile, dec_pts), encoder keypoints of steps t0 .. t1 (B, W + 1, O, k, 3)
        (the last one is the target of the last prediction) and the state after step t1 - 1.
        """
        images = inputs["images"][:, t0 : t1 + 1]
        b, w1 = images.shape[:2]
        w = w1 - 1
        enc, _ = self.attend(images.reshape(b * w1, *images.shape[2:]))
        enc = enc.view(b, w1, *enc.shape[1:])
        torque, tactile = self.somatosensory(inputs["torque"][:, t0:t1].reshape(b * w, -1),
                                             inputs["tactile"][:, t0:t1].reshape(b * w, -1))
        torque, tactile = torque.view(b, w, -1), tactile.view(b, w, -1)
        angle = inputs["angle"][:, t0:t1]
        clock = self.clock(torch.arange(t0, t1)).expand(b, w, 1) if self.config.clock_ticks else None
        angle = self._angle_input(angle, clock)
        steps = []
        for i in range(w):
            hs, state = self.lstm([enc[:, i].reshape(b, -1), angle[:, i], torque[:, i], tactile[:, i]], state)
            steps.append(hs)
        hs = [torch.stack([h[m] for h in steps], 1).reshape(b * w, -1) for m in range(len(steps[0]))]
        dec_pts, angle_n, torque_n, tactile_n = self.predict(hs)
        current = images[:, :w].reshape(b * w, *images.shape[2:])
        images_n = self.decode(self.features(current), dec_pts)
        pred = {"images": images_n, "angle": angle_n, "torque": torque_n, "tactile": tactile_n, "dec_pts": dec_pts}
        return {k: v.view(b, w, *v.shape[1:]) for k, v in pred.items()}, enc, state


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def detach_state(state: tuple) -> tuple:
    """Cut the graph between truncated-BPTT windows; the values carry on."""
    return tuple((h.detach(), c.detach()) for h, c in state)
