"""``dressing-console demos``: scripted-expert demonstrations from the sim, one episode file each.

Wiring above sim and data (the sim never imports the episode writer), like ``console/evaluate.py``.

The paper's demonstration set: the mannequin-size 19 cm foot at 30, 40 and 50 degrees, four demos per
angle, 210 ticks at 20 Hz, known background. Each frame carries the rendered RGB, the sock and foot
masks, the sim Depth signal (relative inverse depth), the arm joints, torques, thumb tactile, the
command and the phase. The masked depth the policy trains on is made from these masks and depth.

Masks (``--masks``): ``oracle`` takes them from the renderer's object ids; ``builtin`` (the default) runs
the console's builtin segmenter the way an online run does: clicked on the first frame by
``auto_prompt`` (an operator's clicks, seeded from the sim truth), then tracking through the episode.
Training on these teaches the policy the edges and flicker it will see online instead of the oracle's
perfect ones. The episode's ``mask_source`` and ``prompts`` say which masks it holds and how they were
seeded. A segmenter failure mid-demo stops the command with one line and that demo is not written.

Labelled rollouts (``--policy CKPT``, DAgger, Ross et al. 2011): a trained policy drives the arms,
blended with the expert (``--expert-weight``), and each frame records the expert's command as the
label. A policy trained on demos alone drifts into states the demos never show (docs/policy.md: it
creeps, or approaches a foot that is not where the demos' foot was); these episodes show it the way
back from exactly those states, and the way back depends on where the foot is, which only the camera
tells it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from console.data.frame import EpisodeFrame, EpisodeMeta
from console.errors import UserError
from console.perception.evaluation import ACCEPT_IOU, click_new_objects
from console.perception.oracle import oracle_masks
from console.perception.segmenter import Segmenter, make_segmenter
from console.robot.state import OBJECTS, ObjectId
from console.sim.evaluate import observe
from console.sim.expert import OPENINGS, ScriptedExpert
from console.sim.judge import Judge
from console.sim.render import check_width, image_height, relative_inverse_depth
from console.sim.scene import SceneCondition
from console.sim.variation import PLACEMENTS, TrialVariation, draw_variation, placed
from console.sim.world import DressingWorld

DEMO_ANGLES = (30.0, 40.0, 50.0)
DEMO_FOOT_CM = 19.0
DEMO_TICKS = 210
MASK_SOURCES = ("oracle", "builtin")
MAX_PERTURB_RAD = 0.05  # beyond this the injected noise, not the expert, decides how a demo goes
DEFAULT_EXPERT_WEIGHT = 0.5  # of the expert's command in what a labelled rollout executes
DEFAULT_MASKS = "builtin"  # the console's default online segmenter: train on the masks it will run on


class DemoSegmentationError(Exception):
    """The segmenter failed on a demo frame (the demo is discarded)."""


class SegmentedMasks:
    """Masks of one demo from a click-prompted segmenter, as online: each object is clicked (by
    ``click_new_objects``, an operator's clicks chosen from the truth) on the first frame it is in
    clear view, and tracked from there; before its click its mask is empty."""

    def __init__(self, name: str, make: Callable[[], Segmenter] | None = None) -> None:
        self.name = name
        self.make = make or (lambda: make_segmenter(name))
        self.segmenter = self.make()
        self.prompts = None  # the clicks so far (PromptSet)
        self.prompt_ticks: dict[str, int] = {}  # object -> the tick it was clicked on

    def __call__(self, tick: int, rgb: np.ndarray, object_ids: np.ndarray) -> np.ndarray:
        try:
            clicked = click_new_objects(self.make, rgb, oracle_masks(object_ids), self.prompts)
            if clicked is not None:
                for obj in OBJECTS:
                    if not clicked.get(obj).empty:
                        self.prompt_ticks.setdefault(obj, tick)
                self.prompts = clicked
                masks = self.segmenter.set_prompts(rgb, clicked).masks
            elif self.prompts is None:
                masks = np.zeros((len(OBJECTS), *rgb.shape[:2]), bool)  # nothing clicked yet: no masks
            else:
                masks = self.segmenter.track(rgb).masks
        except Exception as err:  # noqa: BLE001 - any backend failure discards the demo
            first = (str(err).strip().splitlines() or [type(err).__name__])[0]
            raise DemoSegmentationError(f"{self.name} segmenter failed at tick {tick}: {first}") from None
        return np.asarray(masks, bool)

    def check_complete(self) -> None:
        """Every object was clicked at some tick, else the demo is a failure (no mask to learn from)."""
        missing = [obj for obj in OBJECTS if obj not in self.prompt_ticks]
        if missing:
            raise DemoSegmentationError(f"{', '.join(missing)} never came into clear view with a mask worth keeping "
                                        f"(IoU >= {ACCEPT_IOU} against the truth): nothing was clicked")


def demo_conditions(count: int, seed: int = 0) -> list[tuple[SceneCondition, int]]:
    """(condition, seed) of each demo: the angles in turn, seeds seed, seed+1, ... within an angle."""
    out = []
    for i in range(count):
        angle = DEMO_ANGLES[i % len(DEMO_ANGLES)]
        out.append((SceneCondition(foot_length_cm=DEMO_FOOT_CM, foot_angle_deg=angle), seed + i // len(DEMO_ANGLES)))
    return out


class CommandPerturbation:
    """Noise injected into the commands a demo executes (DART, Laskey et al. 2017), while the episode
    records the expert's own command as the label: the demos then show the arm a little off the
    expert's path and the command that leads back, which a policy needs once its own errors move it
    there. Per arm joint an Ornstein-Uhlenbeck process of std ``std_rad`` and correlation time
    ``ticks`` (smooth, like a tracking error, not a per-tick jitter), seeded by the demo's seed."""

    def __init__(self, joints: int, std_rad: float, seed: int, ticks: float = 10.0):
        self.std, self.rho = std_rad, float(np.exp(-1.0 / ticks))
        self.rng = np.random.default_rng([seed, 0xDA27])
        self.n = self.rng.normal(0.0, std_rad, joints)

    def __call__(self) -> np.ndarray:
        n = self.n
        self.n = self.rho * n + self.std * np.sqrt(1.0 - self.rho ** 2) * self.rng.normal(size=n.shape)
        return n


def demo_frames(model, world: DressingWorld, condition: SceneCondition, seed: int, ticks: int,
                image_width: int, segmented: SegmentedMasks | None = None,
                perturb_rad: float = 0.0, driver=None, expert_weight: float = DEFAULT_EXPERT_WEIGHT,
                opening: str = "foot", variation: TrialVariation | None = None) -> Iterator[tuple[EpisodeFrame, object]]:
    """The frames of one expert demo (and each tick's WorldStep). The image is the camera's view at
    the start of the tick, the command the expert's answer to it; q/tau are measured then too.
    Masks from ``segmented`` (a fresh one per demo), else the oracle's. ``perturb_rad`` > 0 executes
    each command with a ``CommandPerturbation`` of that std on the arm joints (the label stays clean).
    ``driver`` (a controller: ``reset(condition, seed)``, ``act(observation)``) makes it a labelled
    rollout: the arms execute ``expert_weight`` x the expert's command + the rest x the driver's, and
    the label is the expert's command limited to one tick's reach from the measured arm. ``opening``: how
    wide the expert opens the sock (console/sim/expert.py OPENINGS); ``variation``: the trial's, which the
    world and the expert share (default: drawn from condition and seed)."""
    variation = draw_variation(condition, seed) if variation is None else variation
    step = world.reset(condition, seed, variation=variation)
    expert = ScriptedExpert(model, condition, seed, variation=variation, opening=opening)
    arm = model.arm_indices
    perturb = CommandPerturbation(len(arm), perturb_rad, seed) if perturb_rad > 0 else None
    if driver is not None:
        driver.reset(condition, seed)
        reach = model.velocity_limit * world.dt
    for tick in range(ticks):
        obs = observe(world, step, image_width)
        command = expert.act(step)
        executed = np.array(command, dtype=float)
        if driver is not None:
            executed[arm] += (1.0 - expert_weight) * (np.asarray(driver.act(obs), dtype=float)[arm] - executed[arm])
            # the label asks for no more than the arm can do in a tick: a lagging arm is told to hurry, not to jump
            command = step.q + np.clip(np.asarray(command) - step.q, -reach, reach)
        if segmented is None:
            masks = np.stack([obs.object_ids == ObjectId.SOCK, obs.object_ids == ObjectId.FOOT])
        else:
            masks = segmented(tick, obs.rgb, obs.object_ids)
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
        if perturb is not None:
            executed[arm] += perturb()
        step = world.step(executed)


def demo_meta(model, condition: SceneCondition, seed: int, masks: str = "oracle", perturb_rad: float = 0.0,
              policy: str | None = None, expert_weight: float = DEFAULT_EXPERT_WEIGHT,
              opening: str = "foot", placement: str = "mark", heel_offset_x_m: float = 0.0) -> EpisodeMeta:
    perturbed = f", commands executed with {perturb_rad:g} rad joint noise (labels clean)" if perturb_rad > 0 else ""
    if opening != "foot":
        perturbed += f", the expert opening the sock to the {opening}'s width"
    if placement != "mark":
        perturbed += (f", the foot put down {placement} (heel {100 * heel_offset_x_m:+.1f} cm from the footrest's "
                      "mark, negative toward the robot)")
    if policy is not None:
        perturbed += (f", arms driven by policy {policy} blended with the expert at weight {expert_weight:g} "
                      "(labels: the expert's commands)")
    return EpisodeMeta(kind="demo", joint_names=list(model.joint_names), foot_length_cm=condition.foot_length_cm,
                       foot_angle_deg=condition.foot_angle_deg, background=condition.background,
                       motion_pattern="parallel+alternating", source="expert" if policy is None else "expert-labelled policy",
                       seed=seed, notes=f"scripted expert in the sim, {masks} masks{perturbed}", mask_source=masks)


def write_demos(out: Path, count: int, seed: int = 0, image_width: int = 128, ticks: int = DEMO_TICKS,
                model=None, progress=print, masks: str = DEFAULT_MASKS,
                segmenter_factory: Callable[[], Segmenter] | None = None, perturb_rad: float = 0.0,
                policy: str | None = None, expert_weight: float = DEFAULT_EXPERT_WEIGHT,
                opening: str = "foot", placement: str = "mark") -> list[Path]:
    """Write ``count`` demos into ``out`` (created); returns the files. Each file is committed whole.

    ``masks``: "oracle" or a segmenter name ("builtin"); ``segmenter_factory`` builds that segmenter
    (default: the registered backend of that name). ``policy`` (a checkpoint, "shipped") makes them
    labelled rollouts (``demo_frames``'s driver), the policy seeing the masks ``masks`` names. ``opening``:
    how wide the expert opens the sock (console/sim/expert.py OPENINGS); ``placement``: where each demo's
    foot is put down (console/sim/variation.py PLACEMENTS)."""
    from console.data.episodes import EpisodeWriter

    if masks not in MASK_SOURCES:
        raise UserError(f"--masks must be one of {', '.join(MASK_SOURCES)}, got {masks!r}")
    if count < 1:
        raise UserError(f"--count must be at least 1, got {count}")
    if ticks < 1:
        raise UserError(f"--ticks must be at least 1, got {ticks}")
    if not 0.0 <= perturb_rad <= MAX_PERTURB_RAD:
        raise UserError(f"--perturb must be between 0 and {MAX_PERTURB_RAD} rad, got {perturb_rad:g}")
    if not 0.0 <= expert_weight <= 1.0:
        raise UserError(f"--expert-weight must be between 0 and 1, got {expert_weight:g}")
    if opening not in OPENINGS:
        raise UserError(f"--opening must be one of {', '.join(OPENINGS)}, got {opening!r}")
    if placement not in PLACEMENTS:
        raise UserError(f"--placement must be one of {', '.join(PLACEMENTS)}, got {placement!r}")
    width = check_width(image_width)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    if model is None:
        from console.robot.model import RobotModel

        model = RobotModel.load()
    world = DressingWorld(model)
    driver = None
    if policy is not None:
        from console.evaluate import policy_factory

        driver = policy_factory(policy, masks, model)()
    files = []
    for i, (cond, s) in enumerate(demo_conditions(count, seed)):
        kind = "demo" if policy is None else "rollout"  # rollouts can share a folder with the demos
        path = out / f"{kind}_{i:03d}_angle{int(cond.foot_angle_deg)}_seed{s}.h5"
        variation = placed(draw_variation(cond, s), placement, s)
        meta = demo_meta(model, cond, s, masks, perturb_rad, policy, expert_weight, opening, placement,
                         variation.heel_offset_m[0])
        segmented = None if masks == "oracle" else SegmentedMasks(masks, segmenter_factory)
        judge = Judge(ticks)
        writer = EpisodeWriter(path, meta)
        try:
            for frame, step in demo_frames(model, world, cond, s, ticks, width, segmented, perturb_rad, driver,
                                           expert_weight, opening, variation):
                writer.append(frame)
                judge.observe(step)
            result = judge.result()
            meta.outcome = result.to_dict()
            if segmented is not None:
                segmented.check_complete()
                meta.prompts = segmented.prompts.to_json()
                meta.notes += f"; clicked at ticks {segmented.prompt_ticks}"
            writer.close(meta)
        except DemoSegmentationError as err:
            writer.discard()
            raise UserError(f"demo {i + 1}/{count} ({path.name}) not written: {err}") from None
        except BaseException:
            writer.discard()
            raise
        files.append(path)
        if progress is not None:
            progress(f"demo {i + 1}/{count}: {path.name} angle {cond.foot_angle_deg:g} seed {s} "
                     f"phase {result.final_phase.name.lower()} ({ticks} ticks, {width}x{image_height(width)}, "
                     f"{masks} masks)")
    return files


def run_cli(args) -> int:
    write_demos(Path(args.out), int(args.count), int(args.seed), int(args.image_size), int(args.ticks),
                masks=args.masks, perturb_rad=float(args.perturb), policy=args.policy,
                expert_weight=float(args.expert_weight), opening=args.opening,
                placement=args.placement)
    return 0
