"""Record > "Segment a recording": click the sock and the foot on an imported episode's first frame.

Bags carry no masks (``console/data/rosbag.py``). Here the operator picks an unsegmented episode, its
first frame replaces the live image in the camera view, clicks on it (the Prompt tab's Object picks
which object, shift-click = not it; rescaled to the recording's pixels) build its prompts with a
builtin preview of the masks, and Segment runs ``segment_episode`` with the console's backends on a
low-priority thread. Only the controller may rewrite a file; the live segmenter never sees these clicks.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import viser

from console.data.episodes import EpisodeSummary, open_episode
from console.errors import UserError
from console.perception.imported import segment_episode
from console.perception.prompts import PromptSet
from console.perception.segmenter import make_segmenter
from console.threads import lower_priority
from console.ui.context import UiContext
from console.ui.overlay import OverlayOptions, compose

HINT = "_imported recordings without masks are listed here: choose one, then Show first frame_"


@dataclass
class _Draft:
    """An unsegmented episode's first frame shown in the camera view, and the clicks made on it."""

    path: Path
    rgb: np.ndarray  # (H, W, 3) the first frame
    prompts: PromptSet
    history: list[str] = field(default_factory=list)  # the object of each click, in order (for undo)
    masks: np.ndarray | None = None  # the builtin segmenter's preview of the clicks


@dataclass
class _Job:
    """One segmentation running on its own thread; the render thread reads its progress."""

    path: Path
    done: int = 0
    total: int = 0
    result: str | None = None  # one line when finished
    error: str | None = None


_SEGMENTING: set[Path] = set()  # episodes being rewritten now, by any browser
_SEGMENTING_LOCK = threading.Lock()


class SegmentRecording:
    """Record panel > "Segment a recording": an imported (unsegmented) episode's first frame goes to the
    camera view, the operator clicks the sock and the foot on it (the Prompt tab's Object picks which,
    shift-click = not it), then ``segment_episode`` runs the console's segmenter and depth over it on a
    thread. While a frame is shown, clicks on the camera image go here instead of the live segmenter."""

    def __init__(self, ctx: UiContext, client: viser.ClientHandle, on_done):
        self.ctx, self.client, self.on_done = ctx, client, on_done
        g = client.gui
        with g.add_folder("Segment a recording", expand_by_default=False):
            self.choice = g.add_dropdown("Recording", ["—"], initial_value="—")
            self.show = g.add_button("Show first frame", icon="photo", hint="in the camera view (Look through "
                                     "camera): click the sock and the foot; shift-click = not it")
            self.info = g.add_markdown(HINT)
            self.undo = g.add_button("Undo click", icon="arrow-back-up", disabled=True)
            self.run = g.add_button("Segment", icon="wand", disabled=True)
            self.cancel = g.add_button("Cancel", icon="x", disabled=True)
            self.bar = g.add_progress_bar(0.0, visible=False)
        self.draft: _Draft | None = None
        self.job: _Job | None = None
        self._preview = make_segmenter("builtin") if ctx.services.facts().get("segmenter") != "sam2" else None
        self._lock = threading.Lock()
        self._preview_lock = threading.Lock()
        self.show.on_click(lambda e: self.open(e.client_id))
        self.undo.on_click(lambda e: self._undo())
        self.cancel.on_click(lambda e: self.close())
        self.run.on_click(lambda e: self.start(e.client_id))

    def refresh(self, items: list[EpisodeSummary]) -> None:
        names = [s.path.name for s in items if not s.meta.segmented] or ["—"]
        if tuple(self.choice.options) != tuple(names):
            self.choice.options = names

    def _chosen(self) -> Path | None:
        return None if self.choice.value == "—" else self.ctx.services.data_root / "demos" / self.choice.value

    def open(self, client_id: int | None) -> _Draft | None:
        """Show the chosen episode's first frame for clicks."""
        path = self._chosen()
        if not self.ctx.controls(client_id) or path is None:
            self.ctx.notify(self.client, "Nothing to segment", "request control and choose a recording", "red")
            return None
        try:
            with open_episode(path) as ep:
                rgb, has_depth = ep.frame(0).rgb, bool(ep.meta.imported.get("camera_depth"))
        except UserError as err:
            self.ctx.notify(self.client, "Cannot open", str(err), "red")
            return None
        if not has_depth and self.ctx.services.facts().get("depth") != "dam":
            self.ctx.notify(self.client, "Needs Depth Anything", f"{path.name}'s bag had no depth camera: serve "
                            f"with --depth dam to segment it, or import it with --prompts and --depth dam", "red")
            return None
        with self._lock:
            self.draft = _Draft(path, rgb, PromptSet(rgb.shape[:2]))
        self._show_state()
        return self.draft

    def click(self, obj: str, u: float, v: float, positive: bool, image_size: tuple[int, int]) -> bool:
        """A click on the camera image (pixels of ``image_size``); False when no frame is shown here."""
        with self._lock:
            draft = self.draft
        if draft is None:
            return False
        (h, w), (ch, cw) = draft.rgb.shape[:2], image_size
        self._change(lambda d: (d.prompts.add(obj, u * w / cw, v * h / ch, positive), [*d.history, obj]))
        return True

    def _undo(self) -> None:
        self._change(lambda d: (d.prompts.undo(d.history[-1]), d.history[:-1]) if d.history else None)

    def _change(self, edit) -> None:
        """Apply ``edit(draft) -> (prompts, history) | None`` and preview the masks it gives."""
        with self._lock:
            draft = self.draft
        if draft is None:
            return
        try:
            change = edit(draft)
        except UserError as err:
            self.ctx.notify(self.client, "Click not taken", str(err), "red")
            return
        if change is None:
            return
        prompts, history = change
        masks = None
        if self._preview is not None and not prompts.empty:
            with self._preview_lock:  # callbacks may run concurrently; a segmenter is not thread-safe
                masks = self._preview.set_prompts(draft.rgb, prompts).masks
        with self._lock:
            if self.draft is draft:
                draft.prompts, draft.history, draft.masks = prompts, history, masks
        self._show_state()

    def plane_image(self) -> np.ndarray | None:
        """What the camera view shows instead of the live image while a first frame waits for clicks."""
        with self._lock:
            draft = self.draft
        if draft is None:
            return None
        scale = 2 if draft.rgb.shape[1] <= 320 else 1
        return compose(draft.rgb, draft.masks, None, draft.prompts.to_json(), None, None, OverlayOptions(scale=scale))

    def close(self) -> None:
        with self._lock:
            self.draft = None
        self._show_state()

    def start(self, client_id: int | None) -> _Job | None:
        """Segment the shown recording with its clicks, on a thread."""
        with self._lock:
            draft = self.draft
        if not self.ctx.controls(client_id) or draft is None:
            self.ctx.notify(self.client, "Not started", "request control and show a recording's first frame", "red")
            return None
        try:
            draft.prompts.require_complete()
        except UserError as err:
            self.ctx.notify(self.client, "Not started", str(err), "red")
            return None
        with _SEGMENTING_LOCK:
            if draft.path in _SEGMENTING:
                self.ctx.notify(self.client, "Not started", f"{draft.path.name} is being segmented already", "red")
                return None
            _SEGMENTING.add(draft.path)
        self.job = job = _Job(draft.path)
        self.close()
        threading.Thread(target=self._work, args=(job, draft.prompts), name="segment-recording", daemon=True).start()
        return job

    def _work(self, job: _Job, prompts: PromptSet) -> None:
        lower_priority()  # the control loop keeps the cores
        try:
            segmenter, depth = self.ctx.services.recording_backends()

            def progress(done: int, total: int) -> None:
                job.done, job.total = done, total

            res = segment_episode(job.path, prompts, segmenter, depth, progress=progress)
            seen = ", ".join(f"{obj} {100 * v:.0f}%" for obj, v in res.visible.items())
            job.result = f"{res.path.name}: {res.frames} frames with {res.segmenter} (depth {res.depth}); seen {seen}"
        except UserError as err:
            job.error = str(err)
        except Exception as err:  # noqa: BLE001 - a backend failure is shown, never kills the console
            job.error = f"{type(err).__name__}: {err}"
        finally:
            with _SEGMENTING_LOCK:
                _SEGMENTING.discard(job.path)

    def _show_state(self) -> None:
        with self._lock:
            draft = self.draft
        shown = draft is not None
        self.undo.disabled = self.cancel.disabled = not shown
        self.run.disabled = not shown or bool(draft.prompts.missing())
        if shown:
            counts = ", ".join(f"{p.obj} {sum(pt.positive for pt in p.points)}+ {sum(not pt.positive for pt in p.points)}−"
                               for p in draft.prompts.objects)
            self.info.content = f"`{draft.path.name}` first frame in the camera view · clicks: {counts}"
        elif self.job is None:
            self.info.content = HINT

    def set_role(self, controlling: bool) -> None:
        self.show.disabled = not controlling
        if not controlling:
            self.close()

    def update(self) -> None:
        """Render thread: the running job's progress, then its outcome once."""
        job = self.job
        if job is None:
            return
        finished = job.result is not None or job.error is not None
        self.bar.visible = not finished
        if job.total:
            self.bar.value = round(100.0 * job.done / job.total, 1)
        if finished:
            self.job = None
            if job.error:
                self.ctx.notify(self.client, "Not segmented", job.error, "red")
                self.info.content = f"**not segmented:** {job.error}"
            else:
                self.ctx.notify(self.client, "Recording segmented", job.result)
                self.info.content = f"segmented {job.result}"
            self.on_done()
