"""``dressing-console demos``: scripted-expert demonstrations from the sim, one episode file each.

Wiring above sim and data (the sim never imports the episode writer), like ``console/evaluate.py``.

The paper's demonstration set: the mannequin-size 19 cm foot at 30, 40 and 50 degrees, four demos per
angle, 210 ticks at 20 Hz, known background. Each frame carries the rendered RGB, the sock and foot
masks from the renderer's ids, the sim Depth signal (relative inverse depth), the arm joints, torques,
thumb tactile, the command and the phase.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from console.data.frame import EpisodeFrame, EpisodeMeta
from console.errors import UserError
from console.robot.state import ObjectId
from console.sim.evaluate import observe
from console.sim.expert import ScriptedExpert
from console.sim.judge import Judge
from console.sim.render import check_width, image_height, relative_inverse_depth
from console.sim.scene import SceneCondition
from console.sim.world import DressingWorld

DEMO_ANGLES = (30.0, 40.0, 50.0)
DEMO_FOOT_CM = 19.0
DEMO_TICKS = 210


def demo_conditions(count: int, seed: int = 0) -> list[tuple[SceneCondition, int]]:
    """(condition, seed) of each demo: the angles in turn, seeds seed, seed+1, ... within an angle."""
    out = []
    for i in range(count):
        angle = DEMO_ANGLES[i % len(DEMO_ANGLES)]
        out.append((SceneCondition(foot_length_cm=DEMO_FOOT_CM, foot_angle_deg=angle), seed + i // len(DEMO_ANGLES)))
    return out


def demo_frames(model, world: DressingWorld, condition: SceneCondition, seed: int, ticks: int,
                image_width: int) -> Iterator[tuple[EpisodeFrame, object]]:
    """The frames of one expert demo (and each tick's WorldStep). The image is the camera's view at
    the start of the tick, the command the expert's answer to it; q/tau are measured then too."""
    step = world.reset(condition, seed)
    expert = ScriptedExpert(model, condition, seed)
    arm = model.arm_indices
    for tick in range(ticks):
        obs = observe(world, step, image_width)
        command = expert.act(step)
        masks = np.stack([obs.object_ids == ObjectId.SOCK, obs.object_ids == ObjectId.FOOT])
        yield EpisodeFrame(
            t=tick * world.dt,
            rgb=obs.rgb,
            masks=masks,
            depth=relative_inverse_depth(obs.depth_m),
            q=step.q[arm].astype(np.float32),
            tau=step.tau[arm].astype(np.float32),
            tactile=step.tactile.astype(np.float32),
            command=np.asarray(command)[arm].astype(np.float32),
            q_all=step.q.astype(np.float32),
            phase=int(step.phase),
            mode="EXPERT",
        ), step
        step = world.step(command)


def demo_meta(model, condition: SceneCondition, seed: int) -> EpisodeMeta:
    return EpisodeMeta(kind="demo", joint_names=list(model.joint_names), foot_length_cm=condition.foot_length_cm,
                       foot_angle_deg=condition.foot_angle_deg, background=condition.background,
                       motion_pattern="parallel+alternating", source="expert", seed=seed,
                       notes="scripted expert in the sim")


def write_demos(out: Path, count: int, seed: int = 0, image_width: int = 128, ticks: int = DEMO_TICKS,
                model=None, progress=print) -> list[Path]:
    """Write ``count`` demos into ``out`` (created); returns the files. Each file is committed whole."""
    from console.data.episodes import EpisodeWriter

    if count < 1:
        raise UserError(f"--count must be at least 1, got {count}")
    if ticks < 1:
        raise UserError(f"--ticks must be at least 1, got {ticks}")
    width = check_width(image_width)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    if model is None:
        from console.robot.model import RobotModel

        model = RobotModel.load()
    world = DressingWorld(model)
    files = []
    for i, (cond, s) in enumerate(demo_conditions(count, seed)):
        path = out / f"demo_{i:03d}_angle{int(cond.foot_angle_deg)}_seed{s}.h5"
        meta = demo_meta(model, cond, s)
        judge = Judge(ticks)
        writer = EpisodeWriter(path, meta)
        try:
            for frame, step in demo_frames(model, world, cond, s, ticks, width):
                writer.append(frame)
                judge.observe(step)
            result = judge.result()
            meta.outcome = result.to_dict()
            writer.close(meta)
        except BaseException:
            writer.discard()
            raise
        files.append(path)
        if progress is not None:
            progress(f"demo {i + 1}/{count}: {path.name} angle {cond.foot_angle_deg:g} seed {s} "
                     f"phase {result.final_phase.name.lower()} ({ticks} ticks, {width}x{image_height(width)})")
    return files


def run_cli(args) -> int:
    write_demos(Path(args.out), int(args.count), int(args.seed), int(args.image_size), int(args.ticks))
    return 0
