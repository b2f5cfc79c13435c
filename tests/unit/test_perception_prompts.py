"""PromptSet: immutable editing, OBJECTS order, JSON round trip, and one-line errors for bad clicks."""

import json

import pytest

from console.errors import UserError
from console.perception.prompts import PromptPoint, PromptSet
from console.robot.state import OBJECTS


def test_editing_returns_new_sets_in_objects_order():
    empty = PromptSet((96, 128))
    p = empty.add("foot", 10.5, 20.0).add("sock", 3, 4).add("sock", 5, 6, positive=False)
    assert empty.empty and not p.empty
    assert [o.obj for o in p.objects] == list(OBJECTS)
    assert p.get("sock").points == (PromptPoint(3.0, 4.0, True), PromptPoint(5.0, 6.0, False))
    assert p.undo("sock").get("sock").points == (PromptPoint(3.0, 4.0, True),)
    assert p.undo("foot").get("foot").points == ()
    assert p.clear("sock").get("sock").empty and not p.clear("sock").get("foot").empty
    assert p.clear().empty
    assert p.missing() == () and p.clear("foot").missing() == ("foot",)
    with pytest.raises(UserError, match="no prompt for 'foot'"):
        p.clear("foot").require_complete()
    # a negative click alone does not make an object trackable
    assert PromptSet((96, 128)).add("sock", 1, 1, positive=False).add("foot", 2, 2).missing() == ("sock",)


def test_json_round_trip_matches_episode_meta_format():
    p = PromptSet((96, 128)).add("sock", 3.25, 4).add("sock", 5, 6, positive=False).add("foot", 100, 90)
    data = p.to_json()
    assert data == {"sock": [[3.25, 4.0, 1], [5.0, 6.0, 0]], "foot": [[100.0, 90.0, 1]]}
    assert PromptSet.from_json(json.loads(json.dumps(data)), (96, 128)) == p
    assert PromptSet.from_json(json.dumps(data), (96, 128)) == p
    assert PromptSet.from_json({}, (96, 128)).empty


@pytest.mark.parametrize("u, v", [(-0.1, 5), (128, 5), (5, 96), (5, float("nan"))])
def test_click_outside_the_image_is_a_user_error(u, v):
    with pytest.raises(UserError, match="outside the 128x96 camera image"):
        PromptSet((96, 128)).add("sock", u, v)


def test_bad_objects_and_stored_prompts_are_user_errors():
    with pytest.raises(UserError, match="unknown object 'shoe'"):
        PromptSet((96, 128)).add("shoe", 1, 1)
    with pytest.raises(UserError, match="unknown object"):
        PromptSet.from_json({"shoe": [[1, 1, 1]]}, (96, 128))
    with pytest.raises(UserError, match=r"\[u, v, 1\|0\]"):
        PromptSet.from_json({"sock": [[1, 1, 7]]}, (96, 128))
    with pytest.raises(UserError, match="outside"):
        PromptSet.from_json({"sock": [[500, 1, 1]]}, (96, 128))
    with pytest.raises(UserError, match="not valid JSON"):
        PromptSet.from_json("{nope", (96, 128))
    with pytest.raises(UserError, match="u1 > u0"):
        PromptSet((96, 128)).with_box("sock", (50, 10, 40, 20))
    assert PromptSet((96, 128)).with_box("sock", (10, 10, 40, 20)).missing() == ("foot",)
