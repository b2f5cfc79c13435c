"""The model's building blocks: attention encoder, depth-aware spatial softmax, heatmap decoder, SK
attention on sensor vectors and the hierarchical LSTM.

Shapes: B batch, k keypoints, C image channels, H = W image side, S = H - 6 attention-map side (three
3x3 valid convolutions). Keypoints are (x, y, z): x = column / (S - 1), y = row / (S - 1), both in
[0, 1]; z = the attention-weighted value of the object's input image (masked depth), read 3 px inside
the image border so that attention cell (r, c) reads pixel (r + 3, c + 3).
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from console.policy.config import CROP

LRELU_SLOPE = 0.3


def lrelu() -> nn.LeakyReLU:
    return nn.LeakyReLU(LRELU_SLOPE)


def conv_stack(c_in: int, channels: tuple[int, int], c_out: int, grow: bool = False) -> nn.Sequential:
    """Three 3x3 convolutions, each followed by LeakyReLU(0.3): valid (the map shrinks by 2 per layer)
    or, with ``grow``, fully padded (it grows by 2: the same function family and parameter count as a
    stride-1 transposed convolution, but PyTorch's CPU kernels for it are several times faster)."""
    sizes = (c_in, *channels, c_out)
    layers: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:], strict=True):
        layers += [nn.Conv2d(a, b, 3, padding=2 if grow else 0), lrelu()]
    return nn.Sequential(*layers)


class DepthSpatialSoftmax(nn.Module):
    """Spatial softmax per channel -> expected (x, y) on the map and z read from a depth image."""

    def __init__(self, temperature: float = 1e-4, crop: int = CROP):
        super().__init__()
        self.temperature = temperature
        self.crop = crop

    def forward(self, logits: Tensor, depth: Tensor | None) -> tuple[Tensor, Tensor]:
        """logits (B, k, Sh, Sw); depth (B, Sh + 2 crop, Sw + 2 crop) or None (z = 0).

        Returns keypoints (B, k, 3) and the attention maps (B, k, Sh, Sw), each summing to 1.
        """
        b, k, sh, sw = logits.shape
        att = torch.softmax(logits.reshape(b, k, sh * sw) / self.temperature, dim=-1)
        u = torch.linspace(0.0, 1.0, sw, device=logits.device, dtype=logits.dtype)  # column
        v = torch.linspace(0.0, 1.0, sh, device=logits.device, dtype=logits.dtype)  # row
        grid_x = u.repeat(sh)  # (Sh*Sw,) row-major: column index varies fastest
        grid_y = v.repeat_interleave(sw)
        x = att @ grid_x
        y = att @ grid_y
        if depth is None:
            z = torch.zeros_like(x)
        else:
            c = self.crop
            d = depth[:, c : depth.shape[1] - c, c : depth.shape[2] - c].reshape(b, sh * sw, 1)
            z = torch.bmm(att, d).squeeze(-1)
        return torch.stack((x, y, z), dim=-1), att.reshape(b, k, sh, sw)


def mask_centroid(image: Tensor, crop: int = CROP) -> Tensor:
    """image (B, H, W) masked depth -> (B, 1, 3): the centre (x, y) of the pixels above 0, in the attention
    map's coordinates (pixel c is map cell c - crop), and their mean value; an empty mask gives (0.5, 0.5, 0)."""
    b, h, w = image.shape
    mask = (image > 0).to(image.dtype).reshape(b, h * w)
    cols = (torch.arange(w, device=image.device, dtype=image.dtype) - crop) / (w - 2 * crop - 1)
    rows = (torch.arange(h, device=image.device, dtype=image.dtype) - crop) / (h - 2 * crop - 1)
    n = mask.sum(-1)
    eps = 1e-6
    x = (mask @ cols.repeat(h) + 0.5 * eps) / (n + eps)
    y = (mask @ rows.repeat_interleave(w) + 0.5 * eps) / (n + eps)
    z = (mask * image.reshape(b, h * w)).sum(-1) / (n + eps)
    return torch.stack((x, y, z), dim=-1).unsqueeze(1)


def keypoint_heatmap(xy: Tensor, sh: int, sw: int, sigma2: float = 0.1) -> Tensor:
    """Inverse spatial softmax: exp(-d^2 / sigma2) around each (x, y) in normalised units.

    xy (B, k, 2) -> (B, k, Sh, Sw); 1 at the point, e^-1 at distance sqrt(sigma2).
    """
    u = torch.linspace(0.0, 1.0, sw, device=xy.device, dtype=xy.dtype)
    v = torch.linspace(0.0, 1.0, sh, device=xy.device, dtype=xy.dtype)
    dx = u.view(1, 1, 1, sw) - xy[..., 0, None, None]
    dy = v.view(1, 1, sh, 1) - xy[..., 1, None, None]
    return torch.exp(-(dx * dx + dy * dy) / sigma2)


class ObjectAttentionEncoder(nn.Module):
    """One object's encoders: a position stack giving keypoint logits and a feature stack for the decoder."""

    def __init__(self, c_in: int, channels: tuple[int, int], k: int):
        super().__init__()
        self.position = conv_stack(c_in, channels, k)
        self.features = conv_stack(c_in, channels, k)

    def forward(self, image: Tensor) -> tuple[Tensor, Tensor]:
        """image (B, C, H, W) -> (logits, features), both (B, k, H - 6, W - 6)."""
        return self.position(image), self.features(image)


class HeatmapImageDecoder(nn.Module):
    """Next image of one object from the heatmaps of its predicted keypoints times the current features."""

    def __init__(self, c_out: int, channels: tuple[int, int], k: int, sigma2: float = 0.1):
        super().__init__()
        self.sigma2 = sigma2
        self.deconv = conv_stack(k, (channels[1], channels[0]), c_out, grow=True)

    def forward(self, features: Tensor, xy_next: Tensor) -> Tensor:
        """features (B, k, S, S), xy_next (B, k, 2) -> image (B, C, S + 6, S + 6)."""
        heat = keypoint_heatmap(xy_next, features.shape[-2], features.shape[-1], self.sigma2)
        return self.deconv(heat * features)


class SKVector(nn.Module):
    """Selective-kernel attention on a per-step sensor vector, residual: out = x + SK(x).

    The vector (B, D) is viewed as ``groups`` channels along a sensor axis of length D / groups (torque:
    2 arms x 7 joints). Split: one Conv1d per kernel size; fuse: sum, mean over the axis, small FC;
    select: softmax across branches per channel. The projection back is zero-initialised, so the block
    starts as the identity. No BatchNorm: the runner steps with batch 1.
    """

    def __init__(self, dim: int, groups: int = 1, mid: int = 8, kernels: tuple[int, ...] = (3, 5)):
        super().__init__()
        if dim % groups:
            raise ValueError(f"SKVector: dim {dim} is not divisible by groups {groups}")
        self.groups, self.mid = groups, mid
        self.branches = nn.ModuleList(
            nn.Sequential(nn.Conv1d(groups, mid, kk, padding=kk // 2), lrelu()) for kk in kernels
        )
        d = max(mid // 2, 4)
        self.fuse = nn.Sequential(nn.Linear(mid, d), lrelu())
        self.select = nn.Linear(d, mid * len(kernels))
        self.project = nn.Conv1d(mid, groups, 1)
        nn.init.zeros_(self.project.weight)
        nn.init.zeros_(self.project.bias)

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """x (B, D) -> (x + SK(x) (B, D), branch weights (B, M, mid), summing to 1 over M)."""
        b, dim = x.shape
        u = torch.stack([branch(x.view(b, self.groups, dim // self.groups)) for branch in self.branches], 1)
        s = u.sum(1).mean(-1)  # (B, mid)
        w = torch.softmax(self.select(self.fuse(s)).view(b, len(self.branches), self.mid), dim=1)
        v = (w.unsqueeze(-1) * u).sum(1)  # (B, mid, L)
        return x + self.project(v).reshape(b, dim), w


LSTMState = tuple[Tensor, Tensor]


class HierarchicalLSTM(nn.Module):
    """Bottom LSTMs per modality under a union LSTM whose feedback replaces each bottom h (c is kept).

    Per step: (1) the union LSTM reads all bottom h(t-1) concatenated; (2) a Linear maps union h(t) to
    one chunk per modality that replaces that bottom LSTM's h(t-1); the bottom LSTM keeps its c(t-1) and
    steps on its input x_m(t). State: one (h, c) per bottom LSTM, then the union's.
    """

    def __init__(self, input_dims: tuple[int, ...], hidden: int, union_hidden: int):
        super().__init__()
        self.hidden = hidden
        self.bottoms = nn.ModuleList(nn.LSTMCell(d, hidden) for d in input_dims)
        self.union = nn.LSTMCell(hidden * len(input_dims), union_hidden)
        self.feedback = nn.Linear(union_hidden, hidden * len(input_dims))

    def zero_state(self, batch: int, device=None) -> tuple[LSTMState, ...]:
        z = lambda n: torch.zeros(batch, n, device=device)  # noqa: E731
        return (*((z(self.hidden), z(self.hidden)) for _ in self.bottoms),
                (z(self.union.hidden_size), z(self.union.hidden_size)))

    def forward(self, xs: list[Tensor], state: tuple[LSTMState, ...] | None):
        """xs: one (B, D_m) per modality -> (bottom h list, new state)."""
        if state is None:
            state = self.zero_state(xs[0].shape[0], xs[0].device)
        *bottom, union = state
        hu, cu = self.union(torch.cat([h for h, _ in bottom], -1), union)
        fb = self.feedback(hu).split(self.hidden, dim=-1)
        new = [cell(x, (h_fb, c)) for cell, x, h_fb, (_, c) in zip(self.bottoms, xs, fb, bottom, strict=True)]
        return [h for h, _ in new], (*new, (hu, cu))


class FlatLSTM(nn.Module):
    """The no-hierarchy ablation: one LSTM over all modalities concatenated."""

    def __init__(self, input_dims: tuple[int, ...], hidden: int):
        super().__init__()
        self.hidden = hidden
        self.cell = nn.LSTMCell(sum(input_dims), hidden)

    def zero_state(self, batch: int, device=None) -> tuple[LSTMState, ...]:
        return ((torch.zeros(batch, self.hidden, device=device), torch.zeros(batch, self.hidden, device=device)),)

    def forward(self, xs: list[Tensor], state: tuple[LSTMState, ...] | None):
        """xs: one (B, D_m) per modality -> ([h] * modalities, new state)."""
        h, c = self.cell(torch.cat(xs, -1), None if state is None else state[0])
        return [h] * len(xs), ((h, c),)
