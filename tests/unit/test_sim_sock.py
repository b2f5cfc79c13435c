"""Sock-state rules with synthetic thumb positions (foot frame), each failure just past and just inside
its threshold."""

from __future__ import annotations

import numpy as np
import pytest

from console.robot.state import Phase
from console.sim import sock as S
from console.sim.scene import FootModel

FOOT = FootModel(0.25, np.radians(40))
MODEL = S.SockModel(FOOT)
SIDE = np.array([0.0, -1.0, 0.0])  # the left thumb is on the foot frame's -y side


def thumbs(s, width, lateral=0.0, lift=0.0, tilt_dx=0.0):
    c = FOOT.path_point(s) + np.array([0.0, lateral, 0.0]) + FOOT.path_up(s) * lift
    d = SIDE * width / 2 + np.array([tilt_dx / 2, 0.0, 0.0])
    return np.stack([c + d, c - d])


def run(path, width_fn=lambda s: 1.12 * FOOT.max_required_width, **kw):
    st = MODEL.initial(thumbs(path[0], FOOT.rest_width))
    st = MODEL.step(st, thumbs(path[0], FOOT.rest_width), 0.05)  # the thumbs pick up the opening
    for s in path:
        st = MODEL.step(st, thumbs(s, width_fn(s), **kw), 0.05)
    return st


def slide(s0=-0.05, s1=None, n=200):
    return np.linspace(s0, FOOT.s_end + 0.01 if s1 is None else s1, n)


def test_expert_like_slide_dresses_with_phases_in_order():
    st = MODEL.initial(thumbs(-0.05, FOOT.rest_width))
    st = MODEL.step(st, thumbs(-0.05, FOOT.rest_width), 0.05)
    phases, progress = [], []
    for s in slide():
        st = MODEL.step(st, thumbs(s, 1.12 * FOOT.max_required_width), 0.05)
        phases.append(st.phase)
        progress.append(st.progress)
    assert st.failure is None and st.phase == Phase.DONE
    assert phases == sorted(phases) and set(phases) == set(Phase)
    assert np.all(np.diff(progress) >= 0)  # the sock only moves forward


def test_progress_never_goes_back():
    path = np.concatenate([slide(-0.05, 0.15, 80), np.linspace(0.15, 0.05, 20)])
    st = run(path)
    assert st.progress == pytest.approx(0.15, abs=0.01) and st.failure is None


@pytest.mark.parametrize(("lateral", "fails"), [(S.MISALIGNED_LATERAL_M + 0.004, True),
                                                (S.MISALIGNED_LATERAL_M - 0.004, False)])
def test_misaligned_lateral(lateral, fails):
    st = run(slide(-0.05, 0.1, 60), lateral=lateral)
    assert (st.failure == "misaligned_approach") is fails


@pytest.mark.parametrize(("tilt", "fails"), [(S.MISALIGNED_TILT + 0.03, True), (S.MISALIGNED_TILT - 0.03, False)])
def test_misaligned_tilt(tilt, fails):
    w = 1.12 * FOOT.max_required_width
    st = run(slide(-0.05, 0.1, 60), tilt_dx=tilt * w)
    assert (st.failure == "misaligned_approach") is fails


@pytest.mark.parametrize(("factor", "fails"), [(0.97, True), (1.03, False)])
def test_toe_snag_at_contact(factor, fails):
    st = run(slide(-0.05, 0.1, 60), width_fn=lambda s: factor * FOOT.required_width(max(s + 0.005, 0.01)))
    assert (st.failure == "toe_snag") is fails


@pytest.mark.parametrize(("factor", "fails"), [(0.95, True), (1.01, False)])
def test_snag_stall_when_under_stretched_later(factor, fails):
    def width(s):
        return 1.12 * FOOT.max_required_width if s < 0.08 else factor * FOOT.max_required_width
    st = run(slide(), width_fn=width)
    assert (st.failure == "snag_stall") is fails


@pytest.mark.parametrize(("lift", "fails"), [(S.HEEL_CATCH_LIFT_M + 0.005, True), (S.HEEL_CATCH_LIFT_M - 0.005, False)])
def test_heel_catch_when_lifted_before_the_heel(lift, fails):
    st = MODEL.initial(thumbs(-0.05, FOOT.rest_width))
    st = MODEL.step(st, thumbs(-0.05, FOOT.rest_width), 0.05)
    w = 1.12 * FOOT.max_required_width
    for s in slide():
        early = FOOT.s_heel - 0.06 < s < FOOT.s_heel
        st = MODEL.step(st, thumbs(s, w, lift=lift if early else 0.0), 0.05)
    assert (st.failure == "heel_catch") is fails


@pytest.mark.parametrize(("ratio", "fails"), [(S.DROP_WIDTH_PER_L + 0.01, True), (S.DROP_WIDTH_PER_L - 0.01, False)])
def test_sock_dropped_when_overstretched(ratio, fails):
    st = run(slide(-0.1, -0.06, 10), width_fn=lambda s: ratio * FOOT.length)
    assert (st.failure == "sock_dropped") is fails


def test_tactile_model_tension_friction_and_direction():
    rng = np.random.default_rng(0)
    w = 1.12 * FOOT.max_required_width
    st = run(slide(-0.05, -0.04, 3))
    F = MODEL.forces(st, thumbs(-0.04, w), rng)
    # before the toe: pure hoop tension, pulling each thumb toward the other
    strain = w / FOOT.rest_width - 1
    assert np.linalg.norm(F, axis=1) == pytest.approx([S.HOOP_K_N * strain] * 2, abs=0.3)
    assert F[0][1] > 0 and F[1][1] < 0  # left thumb (-y) pulled to +y
    st2 = run(slide(-0.05, FOOT.s_heel, 120))
    F2 = MODEL.forces(st2, thumbs(FOOT.s_heel, w), rng)
    assert np.linalg.norm(F2, axis=1).min() > np.linalg.norm(F, axis=1).max() + 1.0  # friction adds up
    drag = F2.sum(axis=0)
    assert drag @ FOOT.path_tangent(FOOT.s_heel - 0.01) < 0  # against the direction of travel
