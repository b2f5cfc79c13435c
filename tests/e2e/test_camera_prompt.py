"""Click-to-prompt in a real browser: the click lands on the pixel under the cursor (±1 px), shift-click
is a negative point, and the segmenter's mask then shows on the camera image."""

from __future__ import annotations

import numpy as np
import pytest

from console.perception.evaluation import interior_point, iou
from console.perception.oracle import oracle_masks
from tests.e2e.conftest import wait_canvas, wait_for

pytestmark = pytest.mark.e2e


def screen_of_pixel(box, image_size, u, v):
    """With the viewer looking through the head camera, the image fills the canvas height, centred."""
    h, w = image_size
    s = box["height"] / h
    return box["x"] + box["width"] / 2 + (u - w / 2) * s, box["y"] + v * s


def test_click_and_shift_click_prompt_the_segmenter(console_factory, open_page):
    app = console_factory()
    page = open_page(app)
    wait_canvas(page)  # the clicks below go to the camera image drawn in the 3D canvas
    page.get_by_role("button", name="Look through camera").click()
    client = app.server.get_clients()[page.client_id]
    wait_for(lambda: abs(client.camera.fov - app.ui.clients[page.client_id].scene.camera.vfov) < 1e-3)
    wait_for(lambda: (s := app.loop.bus.latest()).perception.rgb is not None and s, timeout=90)  # the sim camera's first frame: its own process starts first (slow on a busy machine)
    truth = oracle_masks(app.robot.read().truth.object_ids)
    u, v = interior_point(truth[1])  # a pixel well inside the foot
    page.get_by_role("button", name="foot", exact=True).click()
    wait_for(lambda: app.ui.clients[page.client_id].prompt.obj.value == "foot")
    box = page.locator("canvas").first.bounding_box()
    x, y = screen_of_pixel(box, app.ui.image_size, u, v)
    page.mouse.click(x, y)
    prompts = wait_for(lambda: app.loop.bus.latest().prompts.get("foot"), timeout=20,
                       message=lambda: f"box {box}, click {(x, y)}, pixel {(u, v)}, log {list(app.ui.ctx.log)[-3:]}")
    (pu, pv, label), = prompts
    assert abs(pu - u) <= 1 and abs(pv - v) <= 1 and label == 1

    # Shift-click a background pixel far from both objects: a negative point for the foot.
    background = ~(truth[0] | truth[1])
    h, w = background.shape
    visible = np.zeros_like(background)
    visible[h // 10: h * 9 // 10, w // 10: w * 6 // 10] = True  # the right of the canvas is under the panel
    bu, bv = interior_point(background & visible)
    x, y = screen_of_pixel(box, app.ui.image_size, bu, bv)
    page.locator("canvas").first.click(position={"x": x - box["x"], "y": y - box["y"]}, modifiers=["Shift"],
                                       force=True)
    prompts = wait_for(lambda: len(app.loop.bus.latest().prompts.get("foot", [])) == 2 and
                       app.loop.bus.latest().prompts["foot"],
                       message=lambda: f"{app.loop.bus.latest().prompts}, {(bu, bv)}, {list(app.ui.ctx.log)[-3:]}")
    nu, nv, label = prompts[1]
    assert abs(nu - bu) <= 1 and abs(nv - bv) <= 1 and label == 0

    # The builtin segmenter now tracks the foot, and the overlay shows its mask on the camera image.
    # Perception runs at its own rate: on a busy machine the first masks may still be those of the first
    # click alone, so wait for a result that has caught up with both points.
    def foot_iou():
        masks = app.loop.bus.latest().perception.masks
        return iou(masks[1], truth[1]) if masks is not None and masks[1].any() else 0.0

    wait_for(lambda: foot_iou() > 0.5, timeout=60, message=lambda: f"foot mask IoU {foot_iou():.2f} (want > 0.5)")
    width = 2 * app.ui.image_size[1]  # the thumbnail is drawn at twice the camera resolution
    count_foot_pixels = f"""() => {{ const e = [...document.images].find(i => i.naturalWidth === {width});
        if (!e) return 0; const c = document.createElement('canvas'); c.width = e.naturalWidth;
        c.height = e.naturalHeight; const g = c.getContext('2d'); g.drawImage(e, 0, 0);
        const d = g.getImageData(0, 0, c.width, c.height).data; let n = 0;
        for (let i = 0; i < d.length; i += 4) {{ if (d[i] > 190 && d[i+1] > 110 && d[i+1] < 215
            && d[i+2] < 130) n++; }} return n; }}"""
    # The outline is drawn in the foot's colour (255, 170, 60); JPEG blurs it, hence the loose bounds.
    wait_for(lambda: page.evaluate(count_foot_pixels) > 20, timeout=30,
             message=lambda: "no foot-coloured mask outline on the camera image")
