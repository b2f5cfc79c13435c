"""Sock-state rules with synthetic thumb positions (foot frame), each failure just past and just inside
its threshold."""

from __future__ import annotations

import numpy as np
import pytest

from console.robot.state import Phase
from console.sim import sock as S
from console.sim.scene import HEEL_ZONE_M, FootModel

FOOT = FootModel(0.25, np.radians(40))
MODEL = S.SockModel(FOOT)
SIDE = np.array([0.0, -1.0, 0.0])  # the left thumb is on the foot frame's -y side


def thumbs(s, width, lateral=0.0, lift=0.0, tilt_dx=0.0):
    c = FOOT.path_point(s) + np.array([0.0, lateral, 0.0]) + FOOT.path_up(s) * lift
    d = SIDE * width / 2 + np.array([tilt_dx / 2, 0.0, 0.0])
    return np.stack([c + d, c - d])


def run(path, width_fn=lambda s: 1.12 * FOOT.max_required_width, **kw):
    st = MODEL.initial(thumbs(path[0], MODEL.rest_width))
    st = MODEL.step(st, thumbs(path[0], MODEL.rest_width), 0.05)  # the thumbs pick up the opening
    for s in path:
        st = MODEL.step(st, thumbs(s, width_fn(s), **kw), 0.05)
    return st


def slide(s0=-0.05, s1=None, n=200):
    return np.linspace(s0, FOOT.s_end + 0.01 if s1 is None else s1, n)


def test_expert_like_slide_dresses_with_phases_in_order():
    st = MODEL.initial(thumbs(-0.05, MODEL.rest_width))
    st = MODEL.step(st, thumbs(-0.05, MODEL.rest_width), 0.05)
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
        return 1.12 * FOOT.max_required_width if s < 0.08 else factor * FOOT.required_width(s + 0.005)
    st = run(slide(), width_fn=width)
    assert (st.failure == "snag_stall") is fails


@pytest.mark.parametrize(("factor", "fails"), [(0.95, True), (1.01, False)])
def test_heel_catch_when_the_heel_holds_an_opening_too_narrow_for_its_girth(factor, fails):
    def width(s):  # wide enough for the sole, not for the heel-ankle girth: the rim stops at the heel
        heel = abs(s + 0.005 - FOOT.s_heel) <= HEEL_ZONE_M
        return factor * FOOT.required_width(FOOT.s_heel) if heel else 1.12 * FOOT.required_width(s + 0.005)
    st = run(slide(), width_fn=width)
    assert (st.failure == "heel_catch") is fails
    if fails:
        assert st.progress < FOOT.s_heel - HEEL_ZONE_M + 0.005  # held where the heel-ankle girth begins
    else:
        assert st.failure is None and st.phase == Phase.DONE


@pytest.mark.parametrize(("up_shin", "fails"), [(0.06, True), (0.02, False)])
def test_a_lifted_opening_cannot_skip_the_heel_by_projecting_onto_the_shin(up_shin, fails):
    """The rim 3 cm before the heel, the opening moved up the shin: projected onto the shin leg it sits
    level with the path, but it is 5.6 cm above the sole at the rim, so the heel catches it."""
    st = run(slide(-0.05, FOOT.s_heel - 0.03, 120))
    assert st.failure is None and st.progress == pytest.approx(FOOT.s_heel - 0.03, abs=0.002)
    w = 1.12 * FOOT.max_required_width
    for _ in range(3):
        st = MODEL.step(st, thumbs(FOOT.s_heel + up_shin, w), 0.05)
    assert (st.failure == "heel_catch") is fails


@pytest.mark.parametrize(("push", "fails"), [(S.TOENAIL_CATCH_M + 0.004, True), (S.TOENAIL_CATCH_M - 0.004, False)])
def test_toenail_snag_when_a_narrow_opening_is_pushed_onto_the_toes(push, fails):
    """The relaxed opening clears the toes' tip but not the forefoot: the rim stops where the girth
    outgrows it, and pushing on past a nail's length catches it."""
    w = MODEL.rest_width
    stop = next(s for s in np.linspace(0.0, 0.05, 501) if FOOT.required_width(s) > w)
    assert 0.0 < stop < S.TOE_PHASE_END_M - 0.01
    st = run(np.concatenate([slide(-0.05, stop + push, 60), np.full(5, stop + push)]), width_fn=lambda s: w)
    assert (st.failure == "toe_snag") is fails
    assert st.progress == pytest.approx(stop, abs=0.003)


@pytest.mark.parametrize(("stiffness", "fails"), [(150.0, True), (20.0, False)])
def test_a_stiff_ankle_snags_an_opening_that_meets_the_toes_low(stiffness, fails):
    """12 mm below the toes' centre line: a flexible ankle lets the toes dip into the opening, a stiff
    one does not and the rim meets the nail."""
    model = S.SockModel(FOOT, ankle_stiffness=stiffness)
    w = FOOT.required_width(S.TOE_CONTACT_S_M) + 0.012
    st = model.initial(thumbs(-0.05, model.rest_width))
    st = model.step(st, thumbs(-0.05, model.rest_width), 0.05)
    for s in slide(-0.05, 0.03, 40):
        st = model.step(st, thumbs(s, w, lift=-0.012), 0.05)
    assert (st.failure == "toe_snag") is fails
    assert st.failure != "misaligned_approach"


def test_one_sock_for_every_foot():
    """The sock's rest, drop width and tension come from the paper's sock, not from the foot; the
    foot sets only what must pass (a 26.5 cm heel needs a wider opening than a 19 cm one)."""
    small, large = S.SockModel(FootModel(0.19, np.radians(40))), S.SockModel(FootModel(0.265, np.radians(40)))
    assert small.rest_width == large.rest_width == S.PAPER_SOCK.rest_width
    assert small.drop_width == large.drop_width == pytest.approx(2.0 * S.PAPER_SOCK.rest_width)  # 100 % (paper)
    assert S.PAPER_SOCK.hoop_k_n == pytest.approx(2 * 0.497e6 * 0.9e-3 * S.PAPER_SOCK.band_height_m)
    assert S.SNAG_STALL_LAG_M == pytest.approx(0.909 * S.PAPER_SOCK.cuff_hold_m)
    assert large.foot.max_required_width > 1.3 * small.foot.max_required_width
    assert large.foot.max_girth == pytest.approx((30.0 + 1.15 * 265) / 1000)  # heel-ankle girth, ANSUR II
    # the relaxed opening clears the toes of the largest foot, its full stretch the heel of the largest
    assert large.rest_width > large.foot.required_width(S.TOE_CONTACT_S_M)
    assert large.drop_width > 1.05 * large.foot.max_required_width
    assert small.rest_width < small.foot.max_required_width  # it must be stretched even for 19 cm


@pytest.mark.parametrize(("lift", "fails"), [(S.HEEL_CATCH_LIFT_M + 0.005, True), (S.HEEL_CATCH_LIFT_M - 0.005, False)])
def test_heel_catch_when_lifted_before_the_heel(lift, fails):
    st = MODEL.initial(thumbs(-0.05, MODEL.rest_width))
    st = MODEL.step(st, thumbs(-0.05, MODEL.rest_width), 0.05)
    w = 1.12 * FOOT.max_required_width
    for s in slide():
        early = FOOT.s_heel - 0.06 < s < FOOT.s_heel
        st = MODEL.step(st, thumbs(s, w, lift=lift if early else 0.0), 0.05)
    assert (st.failure == "heel_catch") is fails


@pytest.mark.parametrize(("strain", "fails"), [(S.PAPER_SOCK.drop_strain + 0.03, True),
                                               (S.PAPER_SOCK.drop_strain - 0.03, False)])
def test_sock_dropped_when_overstretched(strain, fails):
    st = run(slide(-0.1, -0.06, 10), width_fn=lambda s: (1 + strain) * MODEL.rest_width)
    assert (st.failure == "sock_dropped") is fails


def test_tactile_model_tension_friction_and_direction():
    rng = np.random.default_rng(0)
    w = 1.12 * FOOT.max_required_width
    st = run(slide(-0.05, -0.04, 3))
    F = MODEL.forces(st, thumbs(-0.04, w), rng)
    # before the toe: pure hoop tension, pulling each thumb toward the other
    strain = w / MODEL.rest_width - 1
    assert np.linalg.norm(F, axis=1) == pytest.approx([S.PAPER_SOCK.hoop_k_n * strain] * 2, abs=0.3)
    assert F[0][1] > 0 and F[1][1] < 0  # left thumb (-y) pulled to +y
    st2 = run(slide(-0.05, FOOT.s_heel, 120))
    F2 = MODEL.forces(st2, thumbs(FOOT.s_heel, w), rng)
    assert np.linalg.norm(F2, axis=1).min() > np.linalg.norm(F, axis=1).max() + 1.0  # friction adds up
    drag = F2.sum(axis=0)
    assert drag @ FOOT.path_tangent(FOOT.s_heel - 0.01) < 0  # against the direction of travel
