"""Counterbalanced schedules: Williams-design balance, blocks, advancing and resuming."""

from __future__ import annotations

from collections import Counter

import pytest

from console.errors import UserError
from console.trials.schedule import make_schedule, williams_row


@pytest.mark.parametrize("k", [2, 3, 4, 5, 6])
def test_williams_square_balances_positions_and_carry_over(k):
    rows = [williams_row(k, r) for r in range(k if k % 2 == 0 else 2 * k)]
    for row in rows:
        assert sorted(row) == list(range(k))
    positions = Counter((pos, c) for row in rows for pos, c in enumerate(row))
    assert len(set(positions.values())) == 1 and len(positions) == k * k
    pairs = Counter((a, b) for row in rows for a, b in zip(row, row[1:], strict=False))
    assert len(pairs) == k * (k - 1) and len(set(pairs.values())) == 1
    assert williams_row(k, len(rows)) == rows[0]


def test_schedule_blocks_order_and_resume():
    s = make_schedule(
        "P03", 2, methods=("ours", "ACT"), backgrounds=("known", "unknown"), trials_per_condition=5
    )
    assert len(s.slots) == 20
    blocks = [s.slots[i].method + "/" + s.slots[i].background for i in range(0, 20, 5)]
    assert sorted(blocks) == ["ACT/known", "ACT/unknown", "ours/known", "ours/unknown"]
    for b in range(4):
        block = s.slots[5 * b : 5 * b + 5]
        assert [x.trial_index for x in block] == [1, 2, 3, 4, 5]
        assert len({(x.method, x.background) for x in block}) == 1
    orders = {tuple((x.method, x.background) for x in make_schedule("P", n).slots[::5]) for n in range(4)}
    assert len(orders) == 4  # four participants, four different block orders
    first = s.next()
    assert first == s.slots[0] and s.position == 1 and s.current == s.slots[1]
    s.resume(s.slots[:7])
    assert s.position == 7 and s.remaining == s.slots[7:]
    s.resume(s.slots)
    assert s.done and s.current is None
    with pytest.raises(UserError, match="finished all 20 trials"):
        s.next()


def test_ablation_variants_and_bad_schedules():
    s = make_schedule(
        "M",
        0,
        methods=("ours", "ablation:no_dam", "ablation:no_sknet"),
        backgrounds=("known",),
        trials_per_condition=2,
    )
    assert {(x.method, x.variant) for x in s.slots} == {
        ("ours", ""),
        ("ablation", "no_dam"),
        ("ablation", "no_sknet"),
    }
    assert s.slots[0].label.endswith("/ known #1")
    for kwargs, message in [
        (dict(methods=("GPT",)), "unknown method 'GPT'"),
        (dict(methods=("ours:x",)), "only 'ablation' takes a variant"),
        (dict(backgrounds=("beach",)), "unknown background 'beach'"),
        (dict(trials_per_condition=0), "positive integer"),
        (dict(methods=("ours", "ours")), "listed twice"),
        (dict(methods=()), "at least one method"),
    ]:
        with pytest.raises(UserError, match=message):
            make_schedule("P", 0, **kwargs)
