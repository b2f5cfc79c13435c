"""The Snapshot of one tick, built from what the loop holds (control thread; the UI reads it later)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from console.control.snapshot import AutonomyStatus, PerceptionView, RecordingStatus, SafetyStatus, Snapshot
from console.robot.state import RobotState

if TYPE_CHECKING:
    from console.control.loop import ControlLoop


def build_snapshot(loop: ControlLoop, state: RobotState, t0: float) -> Snapshot:
    seen, run, rec = loop.feed.seen, loop.run, loop.recording
    p = seen.result if seen is not None else None
    worker = loop.perception
    teleop_targets = getattr(loop.mode, "hand_targets", None)
    return Snapshot(
        tick=loop.tick, t=t0, mode=loop.mode.kind, q=state.q,
        q_target=loop.q_target if loop.q_target is not None else state.q, tau=state.tau,
        tactile=state.tactile, thumb_tips=loop.model.thumb_tips(state.q),
        hand_targets=None if teleop_targets is None else teleop_targets.copy(),
        phase=state.truth.phase if state.truth is not None else loop.marked_phase,
        controller_id=loop.roles.controller,
        safety=SafetyStatus(loop.estop, loop.fault, loop.last_trip),
        recording=RecordingStatus(rec.active, rec.recorder.frames, rec.recorder.auto_stop_ticks,
                                  str(rec.recorder.path) if rec.recorder.path else None, rec.last_saved, rec.error),
        autonomy=AutonomyStatus(
            active=loop.running is not None, tick=run.tick if run else 0, ticks=run.ticks if run else 0,
            checkpoint=getattr(loop.policy, "name", None), ended=run.ended if run else None,
            keypoints_now=run.keypoints_now if run else None, keypoints_next=run.keypoints_next if run else None,
            policy_ms=run.policy_ms if run else 0.0,
        ),
        perception=PerceptionView(
            frame_index=p.frame_index if p else -1, rgb=seen.rgb if seen is not None else loop.feed.camera_rgb,
            masks=p.masks if p else None, depth=p.depth if p else None,
            latency_ms=p.latency_ms if p else 0.0, error=p.error if p else None,
            depth_m=getattr(state.truth, "depth_m", None),
            rate_hz=worker.rate_hz() if worker is not None else 0.0,
            age_ms=(state.t - seen.frame_t) * 1e3 if seen is not None else None,
        ),
        prompts=loop.prompts.to_json() if loop.prompts is not None else {},
        message=loop.message,
    )
