"""``dressing-console bench sim``: full sim steps per second (expert IK + world step + render), one core.

Each measured step is what a closed-loop episode with images costs: the expert's IK for the tick, the
world's joint/sock/force step, and a camera render at the given width. Rates are per CPU second of
this process (``time.process_time``, BLAS limited to one thread), so a busy machine does not skew them.
"""

from __future__ import annotations

import os
import time


def _steps_per_s(model, width: int, seconds: float) -> float:
    from console.sim.expert import ScriptedExpert
    from console.sim.scene import SceneCondition
    from console.sim.world import DressingWorld

    cond = SceneCondition(foot_length_cm=25.0, foot_angle_deg=40.0, background="unknown_2")
    world = DressingWorld(model, cond, 0)
    expert = ScriptedExpert(model, cond, 0)
    step = world.last
    for _ in range(5):  # warm the caches (camera rays, static layer)
        step = world.step(expert.act(step))
        world.render(width)
    n, t0 = 0, time.process_time()
    while True:
        step = world.step(expert.act(step))
        world.render(width)
        n += 1
        if expert.tick > 200:  # stay inside the moving part of the motion
            world.reset(cond, 0)
            expert.reset(cond, 0)
            step = world.last
        if time.process_time() - t0 >= seconds:
            break
    return n / (time.process_time() - t0)


def run(args) -> dict:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from console.robot.model import RobotModel

    seconds = max(1.0, min(float(getattr(args, "seconds", 10.0)), 30.0) / 3)  # CPU seconds per width
    model = RobotModel.load()
    return {f"steps_per_s_{w}": round(_steps_per_s(model, w, seconds), 1) for w in (64, 128, 256)}
