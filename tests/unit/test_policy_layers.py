"""The policy's building blocks against hand computations."""

import math

import pytest
import torch

from console.policy.layers import (
    DepthSpatialSoftmax,
    FlatLSTM,
    HierarchicalLSTM,
    SKVector,
    keypoint_heatmap,
    mask_centroid,
)

torch.set_num_threads(1)


def one_hot_logits(k, sh, sw, cells):
    logits = torch.zeros(1, k, sh, sw)
    for i, (r, c) in enumerate(cells):
        logits[0, i, r, c] = 1.0
    return logits


@pytest.mark.parametrize("sh,sw", [(10, 10), (7, 12)])
def test_keypoint_convention_x_is_column_y_is_row(sh, sw):
    cells = [(0, 0), (sh - 1, sw - 1), (2, 5), (sh - 1, 0)]
    pts, att = DepthSpatialSoftmax(1e-4)(one_hot_logits(4, sh, sw, cells), None)
    for i, (r, c) in enumerate(cells):
        assert pts[0, i, 0].item() == pytest.approx(c / (sw - 1), abs=1e-6)
        assert pts[0, i, 1].item() == pytest.approx(r / (sh - 1), abs=1e-6)
        assert pts[0, i, 2].item() == 0.0
    assert torch.allclose(att.sum((-1, -2)), torch.ones(1, 4))


def test_z_reads_depth_three_pixels_inside():
    sh, sw = 10, 8
    depth = torch.rand(1, sh + 6, sw + 6)
    cells = [(0, 0), (4, 7), (9, 3)]
    pts, _ = DepthSpatialSoftmax(1e-4)(one_hot_logits(3, sh, sw, cells), depth)
    for i, (r, c) in enumerate(cells):
        assert pts[0, i, 2].item() == pytest.approx(depth[0, r + 3, c + 3].item(), abs=1e-6)


def test_mask_centroid_is_the_masks_centre_in_map_cells_and_its_mean_depth():
    image = torch.zeros(2, 16, 16)  # map side 10: pixel c is cell c - 3
    image[0, 5:8, 9:12] = 0.4  # rows 5-7, columns 9-11: centre pixel (6, 10) = cell (3, 7)
    image[0, 6, 10] = 0.7
    pts = mask_centroid(image)
    assert pts.shape == (2, 1, 3)
    assert pts[0, 0, 0].item() == pytest.approx(7 / 9, abs=1e-5)
    assert pts[0, 0, 1].item() == pytest.approx(3 / 9, abs=1e-5)
    assert pts[0, 0, 2].item() == pytest.approx((8 * 0.4 + 0.7) / 9, abs=1e-5)
    assert pts[1, 0].tolist() == pytest.approx([0.5, 0.5, 0.0], abs=1e-5)  # no mask: the centre, depth 0


def test_z_is_attention_weighted_depth_and_gradients_reach_logits():
    torch.manual_seed(0)
    logits = (1e-4 * torch.randn(2, 3, 6, 6)).requires_grad_()
    depth = torch.rand(2, 12, 12)
    pts, att = DepthSpatialSoftmax(1e-4)(logits, depth)
    expected_z = (att * depth[:, None, 3:-3, 3:-3]).sum((-1, -2))
    assert torch.allclose(pts[..., 2], expected_z, atol=1e-6)
    pts.sum().backward()
    assert logits.grad is not None and torch.isfinite(logits.grad).all() and logits.grad.abs().sum() > 0


def test_heatmap_peaks_at_keypoint_and_is_inverse_e_at_sqrt_point_one():
    s = 51  # grid step 0.02
    xy = torch.tensor([[[0.3, 0.6]]])
    heat = keypoint_heatmap(xy, s, s, 0.1)[0, 0]
    r, c = divmod(int(heat.argmax()), s)
    assert (c, r) == (15, 30) and heat[r, c].item() == pytest.approx(1.0)
    # a point exactly sqrt(0.1) to the right of the keypoint
    xy2 = torch.tensor([[[0.3 - math.sqrt(0.1), 0.6]]])
    assert keypoint_heatmap(xy2, s, s, 0.1)[0, 0, 30, 15].item() == pytest.approx(math.exp(-1), rel=1e-5)


def test_hierarchical_lstm_feedback_replaces_h_keeps_c():
    torch.manual_seed(0)
    dims, hid, uh, b = (3, 2, 4), 5, 6, 2
    net = HierarchicalLSTM(dims, hid, uh)
    xs = [torch.randn(b, d) for d in dims]
    state = tuple((torch.randn(b, hid), torch.randn(b, hid)) for _ in dims) + (
        (torch.randn(b, uh), torch.randn(b, uh)),)

    def cell(c, x, h, cc):  # the LSTM equations written out
        gates = x @ c.weight_ih.T + c.bias_ih + h @ c.weight_hh.T + c.bias_hh
        i, f, g, o = gates.chunk(4, 1)
        c_new = torch.sigmoid(f) * cc + torch.sigmoid(i) * torch.tanh(g)
        return torch.sigmoid(o) * torch.tanh(c_new), c_new

    hu, cu = cell(net.union, torch.cat([h for h, _ in state[:-1]], 1), *state[-1])
    fb = (hu @ net.feedback.weight.T + net.feedback.bias).split(hid, 1)
    expected = [cell(net.bottoms[m], xs[m], fb[m], state[m][1]) for m in range(3)]

    hs, new = net(xs, state)
    for m in range(3):
        assert torch.allclose(hs[m], expected[m][0], atol=1e-6)
        assert torch.allclose(new[m][1], expected[m][1], atol=1e-6)
    assert torch.allclose(new[-1][0], hu, atol=1e-6) and torch.allclose(new[-1][1], cu, atol=1e-6)
    # with a union blind to its input, a bottom's own h(t-1) has no effect at all (it is replaced)
    with torch.no_grad():
        net.union.weight_ih.zero_()
    other = tuple((h + 1.0, c) for h, c in state[:-1]) + (state[-1],)
    assert all(torch.equal(a, b_) for a, b_ in zip(net(xs, state)[0], net(xs, other)[0], strict=True))
    kept = tuple((h, c + 1.0) for h, c in state[:-1]) + (state[-1],)
    assert not torch.allclose(net(xs, state)[0][0], net(xs, kept)[0][0])  # c(t-1) is used
    # None means zero state
    zero = net.zero_state(b)
    assert all(torch.equal(a, b_) for a, b_ in zip(net(xs, None)[0], net(xs, zero)[0], strict=True))


def test_flat_lstm_reads_all_inputs():
    net = FlatLSTM((3, 2), 4)
    hs, state = net([torch.randn(2, 3), torch.randn(2, 2)], None)
    assert len(hs) == 2 and hs[0] is hs[1] and hs[0].shape == (2, 4) and len(state) == 1


@pytest.mark.parametrize("dim,groups", [(14, 2), (2, 1), (4, 1)])
def test_sk_weights_sum_to_one_and_zero_init_is_identity(dim, groups):
    torch.manual_seed(0)
    sk = SKVector(dim, groups, mid=8, kernels=(3, 5))
    x = torch.randn(3, dim)
    y, w = sk(x)
    assert y.shape == x.shape and torch.equal(y, x)  # zero-initialised projection
    assert w.shape == (3, 2, 8) and torch.allclose(w.sum(1), torch.ones(3, 8))
    torch.nn.init.normal_(sk.project.weight)
    y2, _ = sk(x)
    assert not torch.allclose(y2, x)
    y2.sum().backward()
    assert sk.branches[0][0].weight.grad.abs().sum() > 0


def test_sk_parameter_count_matches_note():
    count = lambda m: sum(p.numel() for p in m.parameters())  # noqa: E731
    assert count(SKVector(14, 2)) == 278 and count(SKVector(4, 1)) == 205
