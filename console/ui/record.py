"""Record panel: start / stop / discard / re-record demos, their metadata, the demo list, and replay.

The collecting workflow is Home -> Record -> teleoperate -> auto-stop after N ticks (or Stop) -> keep or
discard -> next, with no dialog in between: Discard after a stop soft-deletes the take just saved,
Re-record does that and starts again. The R key starts and stops. Only deleting a demo from the list
asks once (a modal); nothing is ever destroyed (``soft_delete`` moves files to ``demos/.deleted``).

Replay draws a ghost robot in this client's own scene, driven by a timeline slider over the episode's
``q_all``; it never posts an intent, so it cannot move the real robot, and observers may use it.
Recording intents carry the client id; the loop refuses observers, and the widgets are disabled for them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import viser

from console.control import intents as I
from console.control.snapshot import Snapshot
from console.data.episodes import EpisodeSummary, episode_summary, list_episodes, open_episode
from console.errors import UserError
from console.robot.state import Phase
from console.robot.teleop import Pattern
from console.ui.context import UiContext
from console.ui.segment_recording import SegmentRecording

GHOST_COLOR = (0.35, 0.75, 1.0, 0.45)
LIST_ROWS = 15  # newest demos shown in the table; every demo is in the dropdown


@dataclass(frozen=True)
class Replay:
    """One episode loaded for replay: joint vectors in the live model's order and per-frame facts."""

    path: Path
    q: np.ndarray  # (T, n) rad, RobotModel.joint_names order
    t: np.ndarray  # (T,) s from the first frame
    phase: np.ndarray  # (T,) Phase values
    tactile: np.ndarray  # (T, 2) N


def load_replay(path: Path, joint_names: list[str], home: np.ndarray) -> Replay:
    """Read an episode's joint trajectory, mapping its joint order onto ``joint_names`` (home elsewhere)."""
    with open_episode(path) as ep:
        q_file, t = ep.array("q_all"), ep.array("t")
        phase, tactile = ep.array("phase"), ep.array("tactile")
        names = list(ep.meta.joint_names)
    if not len(t):
        raise UserError(f"episode {path.name} has no frames to replay")
    q = np.tile(np.asarray(home, np.float64), (len(t), 1))
    index = {name: i for i, name in enumerate(names)}
    for j, name in enumerate(joint_names):
        if name in index and index[name] < q_file.shape[1]:
            q[:, j] = q_file[:, index[name]]
    return Replay(Path(path), q, t - t[0], phase, tactile)


class DemoList:
    """The finished demos of ``<data>/demos`` (newest first), with summaries cached by file."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self._cache: dict[tuple[Path, float], EpisodeSummary] = {}
        self.items: list[EpisodeSummary] = []
        self.unfinished = 0
        self.corrupted = 0

    def refresh(self) -> list[EpisodeSummary]:
        listing = list_episodes(self.folder)
        items, cache = [], {}
        for path in listing.complete:
            key = (path, path.stat().st_mtime)
            summary = self._cache.get(key)
            if summary is None:
                try:
                    summary = episode_summary(path)
                except UserError:
                    continue
            cache[key] = summary
            if summary.meta.kind == "demo":
                items.append(summary)
        self._cache = cache
        self.items = sorted(items, key=lambda s: (s.created_unix, s.path.name), reverse=True)
        self.unfinished, self.corrupted = len(listing.unfinished), len(listing.corrupted)
        return self.items

    def markdown(self) -> str:
        if not self.items:
            text = "_no demos recorded yet_"
        else:
            rows = ["| demo | ticks | s | angle | pattern |", "|---|---|---|---|---|"]
            for s in self.items[:LIST_ROWS]:
                angle = "–" if s.meta.foot_angle_deg is None else f"{s.meta.foot_angle_deg:g}°"
                rows.append(f"| {s.path.stem} | {s.num_frames} | {s.duration_s:.1f} | {angle} | "
                            f"{s.meta.motion_pattern} |")
            more = len(self.items) - LIST_ROWS
            text = "\n".join(rows) + (f"\n\n… and {more} older" if more > 0 else "")
        warn = []
        if self.unfinished:
            warn.append(f"{self.unfinished} unfinished (interrupted) recording(s)")
        if self.corrupted:
            warn.append(f"{self.corrupted} unreadable file(s)")
        return f"**{len(self.items)} demos**\n\n{text}" + (f"\n\n⚠ {', '.join(warn)} in demos/" if warn else "")


class RecordPanel:
    def __init__(self, ctx: UiContext, client: viser.ClientHandle):
        self.ctx, self.client = ctx, client
        services = ctx.services
        self.study = services.study
        self.model = services.model
        self.demos = DemoList(Path(services.data_root) / "demos")
        g = client.gui
        self.status = g.add_markdown("_idle_")
        self.progress = g.add_progress_bar(0.0, color="red")
        with g.add_folder("Take", expand_by_default=True):
            self.start = g.add_button("Start recording (R)", icon="player-record", color="red")
            self.stop = g.add_button("Stop (keep)", icon="player-stop", disabled=True)
            self.discard = g.add_button("Discard", icon="trash", hint="while recording: throw it away; after a "
                                        "stop: move the take just saved to demos/.deleted")
            self.rerecord = g.add_button("Re-record", icon="refresh", hint="discard, then start again")
            self.auto_stop = g.add_number("Auto-stop (ticks)", 210, min=0, max=100_000, step=1,
                                          hint="0 = record until Stop; the paper uses 210 (10.5 s at 20 Hz)")
        with g.add_folder("Metadata", expand_by_default=True):
            self.angle = g.add_number("Foot angle (deg)", 40.0, min=-90.0, max=90.0, step=1.0)
            self.pattern = g.add_dropdown("Motion pattern", [p.value for p in Pattern],
                                          initial_value=Pattern.PARALLEL.value)
            self.operator = g.add_text("Operator", "")
            self.notes = g.add_text("Notes", "")
        with g.add_folder("Demos", expand_by_default=True):
            self.table = g.add_markdown("")
            self.choice = g.add_dropdown("Demo", ["—"], initial_value="—")
            self.replay_button = g.add_button("Replay in 3D", icon="player-play")
            self.delete = g.add_button("Delete…", icon="trash", color="gray")
        self.segment = SegmentRecording(ctx, client, on_done=lambda: setattr(self, "_dirty", True))
        with g.add_folder("Replay", expand_by_default=True, visible=False) as self.replay_folder:
            self.timeline = g.add_slider("Frame", 0, 1, 1, 0)
            self.replay_info = g.add_markdown("")
            self.play = g.add_button("Play", icon="player-play")
            self.hide = g.add_button("Close replay", icon="x")
        self._actuation = [self.start, self.stop, self.discard, self.rerecord, self.delete]
        self._controlling = False
        self._last_take: Path | None = None  # the demo saved last by anyone, until kept or discarded
        self._seen_saved: str | None = None
        self._dirty = True
        self._shown: tuple = ()
        self._ghost = None
        self._replay: Replay | None = None
        self._playing_since: tuple[float, float] | None = None  # (monotonic start, episode time at start)

        self.start.on_click(lambda e: self.start_recording(e.client_id))
        self.stop.on_click(lambda e: ctx.post(e.client, I.StopRecording(e.client_id)))
        self.discard.on_click(lambda e: self.discard_take(e.client_id))
        self.rerecord.on_click(lambda e: self.discard_take(e.client_id) and self.start_recording(e.client_id))
        g.add_command("Record start/stop", hotkey="R", description="start a demo recording, or stop (keep) it"
                      ).on_trigger(lambda e: self.toggle(e.client_id))
        self.delete.on_click(lambda e: self._ask_delete(e.client_id))
        self.replay_button.on_click(lambda e: self.open_replay())
        self.timeline.on_update(self._on_timeline)
        self.play.on_click(lambda e: self._toggle_play())
        self.hide.on_click(lambda e: self.close_replay())

    # ---- recording ------------------------------------------------------------------------------

    def meta(self) -> I.DemoContext:
        """What this panel says about the demo (StartRecording.context)."""
        return I.DemoContext(foot_angle_deg=float(self.angle.value), motion_pattern=str(self.pattern.value),
                             operator=self.operator.value.strip(), notes=self.notes.value.strip())

    def start_recording(self, client_id: int | None) -> bool:
        ticks = int(self.auto_stop.value)
        if ticks < 0:
            self.ctx.notify(self.client, "Not started", "auto-stop must be 0 (off) or a positive tick count", "red")
            return False
        return self.ctx.post(self.client, I.StartRecording(client_id, self.meta(), auto_stop_ticks=ticks))

    def toggle(self, client_id: int | None) -> bool:
        snap = self.ctx.latest()
        if snap is not None and snap.recording.active:
            return self.ctx.post(self.client, I.StopRecording(client_id))
        return self.start_recording(client_id)

    def discard_take(self, client_id: int | None) -> bool:
        """Throw away the running recording, or soft-delete the demo saved last (no dialog: it is soft)."""
        if not self.ctx.controls(client_id):
            self.ctx.notify(self.client, "Not allowed", "you are observing: request control first", "red")
            return False
        snap = self.ctx.latest()
        if snap is not None and snap.recording.active:
            return self.ctx.post(self.client, I.StopRecording(client_id, discard=True))
        take, self._last_take = self._last_take, None
        if take is None or not take.exists():
            self.ctx.notify(self.client, "Nothing to discard", "no recording running and no new take saved")
            return True  # re-record still starts
        try:
            moved = self._delete_file(take)
        except UserError as err:
            self.ctx.notify(self.client, "Not discarded", str(err), "red")
            return False
        self.ctx.notify(self.client, "Take discarded", f"{take.name} moved to {moved.parent.name}/")
        return True

    def _delete_file(self, path: Path) -> Path:
        moved = self.study.delete_demo(path)
        if self._replay is not None and self._replay.path == path:
            self.close_replay()
        self._dirty = True
        return moved

    def _ask_delete(self, client_id: int | None) -> None:
        if not self.ctx.controls(client_id):
            self.ctx.notify(self.client, "Not allowed", "you are observing: request control first", "red")
            return
        path = self._chosen()
        if path is None:
            self.ctx.notify(self.client, "Nothing selected", "choose a demo first")
            return
        with self.client.gui.add_modal(f"Delete {path.stem}?") as modal:
            self.client.gui.add_markdown(f"`{path.name}` is moved to `demos/.deleted/` (not destroyed).")
            yes = self.client.gui.add_button("Delete", color="red", icon="trash")
            no = self.client.gui.add_button("Cancel")

        def confirm(event) -> None:
            modal.close()
            if not self.ctx.controls(event.client_id):
                self.ctx.notify(self.client, "Not allowed", "you are observing: request control first", "red")
                return
            try:
                moved = self._delete_file(path)
            except UserError as err:
                self.ctx.notify(self.client, "Not deleted", str(err), "red")
                return
            if self._last_take == path:
                self._last_take = None
            self.ctx.notify(self.client, "Demo deleted", f"{path.name} moved to {moved.parent.name}/")

        yes.on_click(confirm)
        no.on_click(lambda _: modal.close())

    def _chosen(self) -> Path | None:
        name = self.choice.value
        for s in self.demos.items:
            if s.path.name == name:
                return s.path
        return None

    # ---- replay -----------------------------------------------------------------------------------

    def open_replay(self, path: Path | None = None) -> Replay | None:
        path = path or self._chosen()
        if path is None:
            self.ctx.notify(self.client, "Nothing selected", "choose a demo first")
            return None
        try:
            replay = load_replay(path, list(self.model.joint_names), self.model.pose("dressing_home"))
        except UserError as err:
            self.ctx.notify(self.client, "Cannot replay", str(err), "red")
            return None
        if self._ghost is None:
            from console.ui.robot_view import RobotView

            self._ghost = RobotView(self.client, self.model, root="/replay", color=GHOST_COLOR)
        self._ghost.visible = True
        self._replay, self._playing_since = replay, None
        self.play.label = "Play"
        self.timeline.max = max(1, len(replay.q) - 1)
        self.replay_folder.visible = True
        if self.timeline.value != 0:
            self.timeline.value = 0  # fires _on_timeline
        else:
            self.show_frame(0)
        return replay

    def show_frame(self, i: int) -> None:
        replay = self._replay
        if replay is None or self._ghost is None:
            return
        i = int(np.clip(i, 0, len(replay.q) - 1))
        self._ghost.update(replay.q[i])
        phase = Phase(int(replay.phase[i])).name.lower()
        self.replay_info.content = (f"`{replay.path.stem}` frame {i + 1}/{len(replay.q)} · "
                                    f"t {replay.t[i]:.2f} s · {phase} · tactile {replay.tactile[i].max():.1f} N")

    def _on_timeline(self, event) -> None:
        if event.client is not None:
            self._playing_since = None  # the user took the slider
            self.play.label = "Play"
        self.show_frame(int(self.timeline.value))

    def _toggle_play(self) -> None:
        if self._replay is None:
            return
        if self._playing_since is not None:
            self._playing_since = None
            self.play.label = "Play"
            return
        i = int(self.timeline.value)
        if i >= len(self._replay.q) - 1:
            i = 0
        self._playing_since = (time.monotonic(), float(self._replay.t[i]))
        self.play.label = "Pause"

    def close_replay(self) -> None:
        self._replay, self._playing_since = None, None
        self.replay_folder.visible = False
        if self._ghost is not None:
            self._ghost.visible = False

    def _advance_playback(self) -> None:
        replay, since = self._replay, self._playing_since
        if replay is None or since is None:
            return
        t = since[1] + time.monotonic() - since[0]
        i = int(np.searchsorted(replay.t, t, side="right") - 1)
        if i >= len(replay.q) - 1:
            i, self._playing_since = len(replay.q) - 1, None
            self.play.label = "Play"
        if i != int(self.timeline.value):
            self.timeline.value = i

    # ---- the render thread ------------------------------------------------------------------------

    def set_role(self, controlling: bool) -> None:
        self._controlling = controlling
        for w in self._actuation:
            w.disabled = not controlling
        self.segment.set_role(controlling)
        self._shown = ()  # re-apply the recording-dependent states

    def update(self, snap: Snapshot) -> None:
        rec = snap.recording
        if rec.last_saved != self._seen_saved:
            self._seen_saved = rec.last_saved
            self._last_take = self._demo_or_none(rec.last_saved)
            self._dirty = True
        if self._dirty:
            self._dirty = False
            self._refresh_list()
        ticks, total = rec.ticks, rec.auto_stop_ticks
        if rec.active:
            kind = "trial" if rec.path and Path(rec.path).parent != self.demos.folder else "demo"
            of = f" of {total}" if total else ""
            text = f"<span style='color:#ff6b6b'>● REC</span> {kind} **{ticks}{of} ticks** · {ticks / 20:.1f} s"
            value = min(100.0, 100.0 * ticks / total) if total else 100.0 * (ticks % 20) / 20
        else:
            last = Path(rec.last_saved).name if rec.last_saved else None
            text = f"**error:** {rec.error}" if rec.error else (f"saved `{last}`" if last else "_idle_")
            if self._last_take is not None:
                text += " · Discard or Re-record throws it away"
            value = 0.0
        shown = (text, round(value, 1), rec.active)
        if shown != self._shown:
            self._shown = shown
            self.status.content = text
            self.progress.value = round(value, 1)
            self.start.disabled = rec.active or not self._controlling
            self.stop.disabled = not rec.active or not self._controlling
        self._advance_playback()
        self.segment.update()

    def _demo_or_none(self, saved: str | None) -> Path | None:
        """The saved file if it is a demo of this folder (trial files are never a take to discard)."""
        if not saved or Path(saved).parent != self.demos.folder:
            return None
        try:
            return Path(saved) if episode_summary(Path(saved)).meta.kind == "demo" else None
        except UserError:
            return None

    def _refresh_list(self) -> None:
        try:
            self.demos.refresh()
        except UserError as err:
            self.table.content = f"**demo folder:** {err}"
            return
        self.table.content = self.demos.markdown()
        self.segment.refresh(self.demos.items)
        names = [s.path.name for s in self.demos.items] or ["—"]
        newest = self._last_take.name if self._last_take is not None else None
        keep = newest if newest in names else self.choice.value if self.choice.value in names else names[0]
        if tuple(self.choice.options) != tuple(names):
            self.choice.options = names
        if self.choice.value != keep:
            self.choice.value = keep
