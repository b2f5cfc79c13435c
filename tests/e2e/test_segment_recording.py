"""Record > Segment a recording, in a real browser: an imported bag's first frame replaces the live image
in the camera view, clicks (and a shift-click) on it become the recording's prompts, and Segment
rewrites the episode with masks on every frame while the live prompts stay untouched."""

from __future__ import annotations

import numpy as np
import pytest
from playwright.sync_api import Error as PlaywrightError

from console.cli import main
from console.data.episodes import open_episode
from tests.e2e.conftest import wait_canvas, wait_for
from tests.e2e.test_camera_prompt import screen_of_pixel
from tests.fixtures.bags import first_frame_clicks, simulated_take, write_bag, write_profile

pytestmark = pytest.mark.e2e


def test_segment_an_imported_recording_by_clicking_its_first_frame(console_factory, open_page, robot_model,
                                                                    tmp_path):
    take = simulated_take(robot_model, seconds=1.5)
    bag = write_bag(tmp_path / "lab_take.bag", take, "ros1")
    demos = tmp_path / "sessions" / "demos"
    assert main(["import-bag", str(bag), "--profile", str(write_profile(tmp_path / "lab.toml")),
                 "--out", str(demos)]) == 0
    episode = demos / "lab_take.h5"
    app = console_factory()
    page = open_page(app)
    wait_canvas(page)
    page.get_by_role("button", name="Look through camera").click()
    console = app.ui.clients[page.client_id]
    client = app.server.get_clients()[page.client_id]
    wait_for(lambda: abs(client.camera.fov - console.scene.camera.vfov) < 1e-3, timeout=60)
    segment = console.panels["Record"].segment

    page.get_by_role("tab", name="Record").click()
    page.get_by_text("Segment a recording").click()
    wait_for(lambda: segment.choice.value == episode.name, timeout=60, message=lambda: segment.choice.options)
    page.get_by_role("button", name="Show first frame").click()
    draft = wait_for(lambda: segment.draft, timeout=60, message=lambda: list(app.ui.ctx.log)[-3:])
    assert draft.rgb.shape == (96, 128, 3) and app.ui.image_size == (144, 192)  # clicks are rescaled

    page.get_by_role("tab", name="Prompt").click()
    close = page.locator(".mantine-Notification-closeButton")  # the browser's notices cover the image's corner
    for i in reversed(range(close.count())):
        try:
            close.nth(i).click(timeout=5_000, force=True)
        except PlaywrightError:
            if close.nth(i).is_visible():  # still there: clicking it really failed
                raise
            # else the notice closed itself meanwhile: nothing left to click away
    box = page.locator("canvas").first.bounding_box()
    clicks = first_frame_clicks(take)
    scale = app.ui.image_size[1] / draft.rgb.shape[1]
    n = 0
    for obj in ("sock", "foot"):
        page.get_by_role("button", name=obj, exact=True).click()
        wait_for(lambda obj=obj: console.prompt.obj.value == obj, timeout=60)
        for u, v, label in clicks[obj]:
            x, y = screen_of_pixel(box, app.ui.image_size, u * scale, v * scale)
            page.locator("canvas").first.click(position={"x": x - box["x"], "y": y - box["y"]},
                                               modifiers=[] if label else ["Shift"], force=True)
            n += 1
            wait_for(lambda n=n: len(segment.draft.history) == n, timeout=60,
                     message=lambda: f"{segment.draft.prompts.to_json()}, {list(app.ui.ctx.log)[-3:]}")
    got = segment.draft.prompts.to_json()
    for obj in ("sock", "foot"):
        assert len(got[obj]) == len(clicks[obj])
        for (u, v, label), (cu, cv, clabel) in zip(got[obj], clicks[obj], strict=True):
            assert abs(u - cu) <= 1 and abs(v - cv) <= 1 and label == clabel
    assert segment.draft.masks is not None and segment.draft.masks.any(axis=(1, 2)).all()  # the preview
    assert app.loop.bus.latest().prompts == {}  # the live segmenter got none of these clicks

    page.get_by_role("tab", name="Record").click()
    page.get_by_role("button", name="Segment", exact=True).click()
    wait_for(lambda: segment.job is None and segment.draft is None and "segmented" in segment.info.content,
             timeout=120, message=lambda: segment.info.content)
    with open_episode(episode) as ep:
        assert ep.meta.segmented and ep.meta.imported["segmentation"]["segmenter"] == "builtin"
        assert ep.meta.imported["segmentation"]["depth"] == "camera"
        masks = ep.array("masks")
        assert masks.any(axis=(2, 3)).all() and np.count_nonzero(ep.array("depth")) > 0
    wait_for(lambda: segment.choice.options == ("—",), timeout=60, message=lambda: segment.choice.options)
