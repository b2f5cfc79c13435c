"""Training: teacher forcing with truncated back-propagation through time, the paper's loss weights,
Adam, input noise and image augmentation (console/policy/augment.py), best held-out checkpoint plus
candidates every K epochs for closed-loop selection (console/selection.py), resumable.

Memory and time on a CPU: full BPTT over 210 steps keeps every step's conv activations (about 10 MB
per sample-step at 64 px), so batch 12 x 210 would need ~25 GB. We cut each sequence into windows of
``window`` steps; the LSTM state is carried across windows and detached, so memory is bounded by one
window (batch x window sample-steps) and each window is one Adam step (more updates per epoch).
Within a window only the LSTM cells run step by step (``PolicyModel.forward_window``).

Measured on the shared 2-core development machine (other jobs running, so pessimistic): one window
of batch 5 x 30 steps (forward, backward, Adam) takes 0.34 s for ``default`` and 4.6 s for ``paper``
(1 thread, load ~4); an epoch of 10 training episodes is 14 windows plus a held-out pass. So
``paper`` needs ~65 s per epoch here, ~7.5 days for its 10,000 epochs: it is for a GPU. ``default``
(32 px, 8/16 channels, 200 epochs) is 6-12 s per epoch, 20-40 minutes, peak RSS about 2 GB.
"""

from __future__ import annotations

import math
import resource
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from console.errors import UserError
from console.policy.augment import Augmentation, augment_images
from console.policy.checkpoint import Checkpoint, atomic_torch_save, save_checkpoint
from console.policy.config import PolicyConfig
from console.policy.data import VECTORS, Normalizer, PolicyDataset, held_out_split, load_demos
from console.policy.model import PolicyModel, count_parameters, detach_state

TERMS = ("image", "angle", "torque", "tactile", "keypoint")
MIX_PARTNERS = ("batch", "other_angle")  # TrainConfig.angle_mix_partner


@dataclass(frozen=True)
class LossWeights:
    """The paper's weights of the MSE terms."""

    image: float = 0.1
    angle: float = 1.5
    torque: float = 1.0
    tactile: float = 0.2
    keypoint: float = 0.1


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 10_000
    batch_size: int = 5  # episodes per batch
    window: int = 0  # truncated-BPTT window in steps; 0 = the whole sequence
    lr: float = 1e-3
    # None: a constant rate (the paper's). A rate: cosine decay from ``lr`` at the first epoch to this at the
    # last, for the precision a head needs to steer within centimetres (docs/policy.md "The head's precision").
    lr_final: float | None = None
    eps: float = 1e-7
    weights: LossWeights = field(default_factory=LossWeights)
    keypoint_warmup_epochs: int = 1000  # S-curve of the keypoint weight, counted in epochs; 0 = none
    # The keypoint term pulls the predicted keypoints toward the encoder's next ones and, unless detached,
    # the encoder's toward the predictions: constant keypoints satisfy it best (a soft attention collapsed
    # to the map's centre, docs/policy.md "What the camera gives the network"). Detached, only the other
    # terms shape the attention.
    keypoint_target_detached: bool = False
    vector_noise: float = 0.1  # std of Gaussian noise on normalised vector inputs (targets stay clean)
    force_noise: float | None = None  # the std on the torque and tactile inputs alone (None: vector_noise)
    image_noise: float = 0.02
    # Teacher-forced, the recorded angles already say which demo this is, and the network learned to
    # extrapolate them instead of reading the camera (docs/policy.md "The angle input's shortcut"). The angle
    # input is pulled toward another episode's by a fraction drawn from U(0, angle_mix) per episode and
    # batch; targets stay this episode's.
    angle_mix: float = 0.0
    # Whose angles: "batch" (another episode of the batch) or "other_angle" (a training episode at another foot
    # angle, of the same trial seed when there is one). The demos of one seed share the gather and its timing
    # (common random numbers), so that partner differs only in the approach the foot's angle asks for.
    angle_mix_partner: str = "batch"
    held_out: int = 2  # episodes kept out for checkpoint selection
    clip_grad: float = 1.0  # max gradient norm; 0 = none
    # "measured" (the paper: the angle at t + 1) or "command" (the target sent at t). Joint 7 is compliant
    # and lags its target, so sending a learned *measured* angle as the next target lags twice.
    angle_target: str = "measured"
    threads: int = 1  # measured: on a shared 2-core machine 2 threads were 3x slower than 1
    seed: int = 0
    resume_every_s: float = 20.0  # how often <out>.resume is rewritten (and after the last epoch)
    # Augmentation of the object images (console/policy/augment.py; inputs only, 0 = off), in network px.
    aug_edge_px: float = 0.0  # online segmenters' edges differ from the demos' by a fraction of a pixel
    aug_hole_prob: float = 0.0  # highlights and occluders punch holes in online masks
    aug_hole_px: int = 2  # side of such a hole (2 px at 32 px = 8 camera px at 128)
    aug_shift_px: int = 0  # an online mask can sit a few camera px off where the demo's would be
    aug_depth_scale: float = 0.0  # Depth Anything's relative depth has its own scale in every frame
    aug_depth_noise: float = 0.0  # ... and per-pixel noise where the sim's depth is exact
    # Save a candidate checkpoint every K epochs (<out stem>.candidates/), for closed-loop selection
    # (console/selection.py): held-out loss does not rank checkpoints by closed-loop success. 0 = none.
    candidate_every: int = 0
    # Episodes drawn (uniformly, afresh) for each epoch; 0 = all of them. Fine-tuning on aggregated labelled
    # rollouts otherwise costs more every round (docs/policy.md "A fine-tune of bounded cost").
    episodes_per_epoch: int = 0
    # With ``init``: save the starting weights as candidate epoch 0, scored on this run's held-out split, so a
    # closed-loop selection keeps the input when no fine-tuned epoch beats it (a DAgger round's selection often
    # has nothing but failures to choose from: docs/policy.md).
    candidate_init: bool = False

    def __post_init__(self):
        """The ranges behind the command line's training flags (``train_from_args`` names the flag)."""
        if not 0 <= self.angle_mix <= 1:
            raise ValueError(f"angle_mix must be between 0 and 1, got {self.angle_mix:g}")
        if self.angle_mix_partner not in MIX_PARTNERS:  # a misspelt mode would quietly mix within the batch
            raise ValueError(f"unknown angle_mix_partner {self.angle_mix_partner!r}; choose one of {', '.join(MIX_PARTNERS)}")
        if self.lr_final is not None and not 0 < self.lr_final <= self.lr:
            raise ValueError(f"lr_final must be above 0 and at most lr {self.lr:g}, got {self.lr_final:g}")
        if not 0 <= self.vector_noise <= 1:
            raise ValueError(f"vector_noise must be between 0 and 1 (normalised units), got {self.vector_noise:g}")
        if self.episodes_per_epoch < 0:
            raise ValueError(f"episodes_per_epoch must be 0 (all) or more, got {self.episodes_per_epoch}")

    @property
    def augmentation(self) -> Augmentation:
        return Augmentation(self.aug_edge_px, self.aug_hole_prob, self.aug_hole_px, self.aug_shift_px,
                            self.aug_depth_scale, self.aug_depth_noise)


# The recipe's augmentation (docs/policy.md "Recipe"): mask edges up to 1 px, a 2 px hole in one object
# image in five, shifts of up to 1 px (4 camera px at 32 px), depth scale 5 % and noise 0.01.
RECIPE_AUGMENTATION = {"aug_edge_px": 1.0, "aug_hole_prob": 0.2, "aug_hole_px": 2, "aug_shift_px": 1,
                       "aug_depth_scale": 0.05, "aug_depth_noise": 0.01}
NO_AUGMENTATION = {k: 0 for k in RECIPE_AUGMENTATION if k != "aug_hole_px"}

PRESETS: dict[str, tuple[PolicyConfig, TrainConfig]] = {
    # The paper's network and schedule (10,000 epochs; full BPTT fits a GPU, not this CPU), our augmentation.
    "paper": (PolicyConfig(), TrainConfig(**RECIPE_AUGMENTATION, candidate_every=500)),
    # Sized for 2 CPU cores, ~30 min, < 6 GB on 12 demos x 210 steps (measurements in the module docstring).
    # Learns the command sent each tick as the next angle (see TrainConfig.angle_target).
    "default": (PolicyConfig(image_size=32, channels=(8, 16)),
                TrainConfig(epochs=200, batch_size=5, window=30, keypoint_warmup_epochs=20, angle_target="command",
                            **RECIPE_AUGMENTATION, candidate_every=20)),
    # Seconds, for tests and smoke runs.
    "tiny": (PolicyConfig(image_size=16, keypoints=3, channels=(4, 8), hidden=16, union_hidden=8, flat_hidden=16),
             TrainConfig(epochs=3, batch_size=2, window=10, keypoint_warmup_epochs=1, held_out=1,
                         **RECIPE_AUGMENTATION)),
}


@dataclass(frozen=True)
class TrainResult:
    checkpoint: Path
    best_epoch: int
    best_loss: float  # held-out (or training, when nothing is held out) weighted loss at full keypoint weight
    epochs_run: int  # in this call (a resumed run counts only its new epochs)
    wall_s: float
    peak_rss_mb: float  # this process's peak resident memory so far
    history: list = field(default_factory=list)  # per epoch: {"epoch", "train": {...}, "held_out": {...}}
    candidates: tuple[Path, ...] = ()  # every candidate checkpoint in <out stem>.candidates/, by epoch


def keypoint_warmup(epoch: float, decay_end: int) -> float:
    """S-curve s - sin(2 pi s) / (2 pi), s = epoch / decay_end clipped to [0, 1]; 1 when decay_end is 0."""
    if decay_end <= 0:
        return 1.0
    s = min(max(epoch / decay_end, 0.0), 1.0)
    return s - math.sin(2 * math.pi * s) / (2 * math.pi)


def learning_rate(tc: TrainConfig, epoch: int) -> float:
    """Adam's rate in ``epoch`` (0-based): ``lr``, or cosine from ``lr`` to ``lr_final`` over the run's epochs."""
    if tc.lr_final is None or tc.epochs <= 1:
        return tc.lr
    s = min(epoch / (tc.epochs - 1), 1.0)
    return tc.lr_final + 0.5 * (tc.lr - tc.lr_final) * (1.0 + math.cos(math.pi * s))


def to_tensors(arrays: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
    return {k: torch.from_numpy(np.ascontiguousarray(v, np.float32)) for k, v in arrays.items()}


def loss_terms(pred: dict, enc: torch.Tensor, targets: dict, detach_target: bool = False) -> dict:
    """MSE per term: prediction at t vs target at t + 1; keypoints dec[t] vs enc[t + 1].

    pred: name -> (B, W, ...) made at steps t0..t1-1; targets: name -> (B, W, ...) clean values at
    t0+1..t1; enc (B, W + 1, O, k, 3) encoder keypoints at t0..t1.
    """
    nxt = enc[:, 1:].detach() if detach_target else enc[:, 1:]
    terms = {"image": torch.mean((pred["images"] - targets["images"]) ** 2)}
    terms.update({n: torch.mean((pred[n] - targets[n]) ** 2) for n in VECTORS})
    terms["keypoint"] = torch.mean((pred["dec_pts"] - nxt) ** 2)
    return terms


def weighted(terms: dict, w: LossWeights, keypoint_scale: float) -> torch.Tensor:
    return (w.image * terms["image"] + w.angle * terms["angle"] + w.torque * terms["torque"]
            + w.tactile * terms["tactile"] + keypoint_scale * w.keypoint * terms["keypoint"])


def window_loss(model: PolicyModel, inputs: dict, clean: dict, t0: int, t1: int, state, weights: LossWeights,
                keypoint_scale: float, detach_keypoint_target: bool = False):
    """Loss of one window: steps t0 .. t1-1 on (noisy) ``inputs`` against ``clean`` targets t0+1 .. t1
    (``clean["angle_target"]``, when present, replaces the angle target).

    Returns (weighted loss, terms, state after step t1 - 1).
    """
    pred, enc, state = model.forward_window(inputs, t0, t1, state)
    targets = {k: v[:, t0 + 1 : t1 + 1] for k, v in clean.items()}
    if "angle_target" in targets:
        targets["angle"] = targets.pop("angle_target")
    terms = loss_terms(pred, enc, targets, detach_keypoint_target)
    return weighted(terms, weights, keypoint_scale), terms, state


def window_bounds(steps: int, window: int, offset: int) -> list[tuple[int, int]]:
    """Windows (t0, t1) covering predictions 0 .. steps-2; the first ends at ``offset`` (varies per epoch)."""
    last = steps - 1
    if window <= 0 or window >= last:
        return [(0, last)]
    cuts = [0, *range(offset, last, window), last]
    cuts = sorted(set(cuts))
    return list(zip(cuts[:-1], cuts[1:], strict=True))


def mix_partners(conditions: tuple[dict, ...]) -> list[list[int]]:
    """Per episode, the episodes its angle input may be mixed with under ``angle_mix_partner="other_angle"``:
    those at another foot angle and the same seed, else any at another angle, else any other."""
    n = len(conditions)
    angle = [c.get("foot_angle_deg") for c in conditions]
    seed = [c.get("seed") for c in conditions]
    out = []
    for i in range(n):
        others = [j for j in range(n) if j != i]
        across = [j for j in others if angle[j] != angle[i]]
        same_seed = [j for j in across if seed[i] is not None and seed[j] == seed[i]]
        out.append(same_seed or across or others)
    return out


def noisy(data: dict, cfg: TrainConfig, gen: torch.Generator, images: str = "masked_depth",
          partner_angle: torch.Tensor | None = None) -> dict:
    """Augmentation and noise on the network's inputs (images and vectors); anything else (targets)
    passes through. ``images``: "masked_depth", "mask" (no depth noise) or "rgb" (no augmentation).
    ``partner_angle`` (like ``data["angle"]``): whose angles the angle mix pulls toward (default: another
    episode of the batch)."""
    out = dict(data)
    b = data["angle"].shape[0]
    if cfg.angle_mix > 0 and (b > 1 or partner_angle is not None):
        if partner_angle is None:
            shift = int(torch.randint(1, b, (1,), generator=gen))  # another episode for every episode
            partner_angle = torch.roll(data["angle"], shift, 0)
        lam = cfg.angle_mix * torch.rand(b, *([1] * (data["angle"].dim() - 1)), generator=gen)
        out["angle"] = data["angle"] + lam * (partner_angle - data["angle"])
    if images != "rgb":
        out["images"] = augment_images(data["images"], cfg.augmentation, gen, masked_depth=images == "masked_depth")
    for name in ("images", *VECTORS):
        std = {"images": cfg.image_noise, "angle": cfg.vector_noise}.get(
            name, cfg.vector_noise if cfg.force_noise is None else cfg.force_noise)
        if std > 0:
            out[name] = out[name] + std * torch.randn(data[name].shape, generator=gen)
    return out


@torch.no_grad()
def evaluate(model: PolicyModel, data: dict, cfg: TrainConfig) -> dict:
    """Clean teacher-forced loss over whole sequences (full keypoint weight), per term and total."""
    model.eval()
    steps = data["images"].shape[1]
    total, terms, _ = window_loss(model, data, data, 0, steps - 1, None, cfg.weights, 1.0)
    result = {k: float(v) for k, v in terms.items()}
    result["total"] = float(total)
    model.train()
    return result


def score_of(model: PolicyModel, held_data: dict | None, train_data: dict, cfg: TrainConfig) -> tuple[float, dict | None]:
    """An epoch's score (the held-out total, or the training total without held-out episodes) and its terms."""
    held = evaluate(model, held_data, cfg) if held_data is not None else None
    return (held["total"] if held else evaluate(model, train_data, cfg)["total"]), held


def resume_path(out: Path) -> Path:
    return out.with_name(out.name + ".resume")


def candidates_dir(out: Path) -> Path:
    """Where the candidate checkpoints of the run writing ``out`` go: ``<out stem>.candidates/``."""
    out = Path(out)
    return out.with_name(out.stem + ".candidates")


def list_candidates(out: Path) -> list[Path]:
    """The candidate checkpoints of ``out``'s run, in epoch order."""
    folder = candidates_dir(out)
    return sorted(folder.glob("epoch_*.pt")) if folder.is_dir() else []


def image_kind(config: PolicyConfig) -> str:
    """What the object images hold, for the augmentation: masked depth, binary masks or RGB."""
    return {"no_sam_dam": "rgb", "no_dam": "mask"}.get(config.variant, "masked_depth")


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def train(config: PolicyConfig, dataset: PolicyDataset, out: str | Path, train_config: TrainConfig | None = None,
          resume: bool = False, progress: bool = True, preset: str = "", init: Checkpoint | None = None) -> TrainResult:
    """Train on ``dataset`` and keep the best held-out model at ``out``.

    ``<out>.resume`` holds the latest weights, optimizer, RNG and epoch (atomically rewritten every
    ``resume_every_s`` and after the last epoch); ``resume=True`` continues from it, also to extend a
    finished run with more epochs. ``init`` starts from a trained checkpoint's weights and normaliser
    (its config replaces ``config``; the keypoint weight starts full): fine-tuning on aggregated
    labelled rollouts (console/demos.py) costs a fraction of a run from scratch.
    """
    tc = train_config or TrainConfig()
    if init is not None:
        config, tc = init.config, replace(tc, keypoint_warmup_epochs=0)
    out = Path(out)
    torch.set_num_threads(max(1, tc.threads))
    torch.manual_seed(tc.seed)
    train_idx, held_idx = held_out_split(dataset, tc.held_out, tc.seed)
    train_set = dataset.subset(train_idx)
    output, horizon = config.angle_output, config.angle_horizon
    fit = {n: getattr(train_set, n) for n in VECTORS}
    target = train_set.next_angle_target(tc.angle_target, horizon)
    reference = None
    if output == "reference":
        reference = target.mean(0)
        fit["angle_residual"] = target - reference
    elif output != "absolute":
        fit["angle_delta"] = train_set.angle_delta(target)
    norm = init.normalizer if init is not None else Normalizer.fit(fit, reference)
    train_data = to_tensors(train_set.normalized(norm, tc.angle_target, output, horizon))
    held_data = (to_tensors(dataset.subset(held_idx).normalized(norm, tc.angle_target, output, horizon))
                 if held_idx else None)
    model = PolicyModel(config)
    if init is not None:
        model.load_state_dict(init.state_dict)
    opt = torch.optim.Adam(model.parameters(), lr=tc.lr, eps=tc.eps)
    rng = np.random.default_rng(tc.seed)
    gen = torch.Generator().manual_seed(tc.seed)
    start, best_loss, best_epoch, history = 0, math.inf, -1, []
    rpath = resume_path(out)
    identity = {"config": config.to_dict(), "train_config": asdict(tc), "episodes": list(dataset.names),
                "steps": dataset.num_steps, "init": str(init.path) if init is not None else None}
    if resume:
        if not rpath.is_file():
            raise UserError(f"nothing to resume: {rpath} does not exist")
        try:
            st = torch.load(rpath, map_location="cpu", weights_only=True)
        except Exception as err:
            raise UserError(f"{rpath} is not a readable resume state: {type(err).__name__}") from None
        mine, theirs = _resume_identity(identity), _resume_identity(st["identity"])
        mismatch = [k for k in mine if theirs.get(k) != mine[k]]
        if mismatch:
            raise UserError(f"cannot resume from {rpath}: its {', '.join(mismatch)} differ from this run")
        model.load_state_dict(st["model"])
        opt.load_state_dict(st["optimizer"])
        rng.bit_generator.state = st["numpy_rng"]
        gen.set_state(st["torch_rng"])
        start, best_loss, best_epoch, history = st["epoch"], st["best_loss"], st["best_epoch"], st["history"]
    summary = dataset.summary()
    summary.update(train_episodes=[dataset.names[i] for i in train_idx] if dataset.names else train_idx,
                   held_out_episodes=[dataset.names[i] for i in held_idx] if dataset.names else held_idx)
    if not resume:
        for stale in list_candidates(out):  # an earlier run's candidates must not be selected from
            stale.unlink()
    kind = image_kind(config)

    def checkpoint_at(epoch: int, loss: float, held: dict | None) -> Checkpoint:
        return Checkpoint(config, norm, model.state_dict(), summary, {
            "preset": preset, "train_config": asdict(tc), "epoch": epoch, "epochs": tc.epochs,
            "held_out_loss": loss, "held_out_terms": held, "parameters": count_parameters(model),
            "init": identity["init"],
            "augmentation": asdict(tc.augmentation) | {"images": kind}})

    if tc.candidate_init and init is not None and start == 0:  # the input, scored as every epoch is
        score, held = score_of(model, held_data, train_data, tc)
        save_checkpoint(candidates_dir(out) / "epoch_00000.pt", checkpoint_at(0, score, held))
    t_start = last_resume_save = time.perf_counter()
    n, steps = len(train_idx), dataset.num_steps
    across = tc.angle_mix > 0 and tc.angle_mix_partner == "other_angle" and n > 1
    partners = mix_partners(train_set.conditions) if across else None
    bar = _progress(start, tc.epochs, progress)
    model.train()
    for epoch in range(start, tc.epochs):
        kp_scale = keypoint_warmup(epoch, tc.keypoint_warmup_epochs)
        for group in opt.param_groups:
            group["lr"] = learning_rate(tc, epoch)
        sums = dict.fromkeys((*TERMS, "total"), 0.0)
        count = 0
        order = torch.from_numpy(rng.permutation(n)[:tc.episodes_per_epoch or n])
        for b0 in range(0, len(order), tc.batch_size):
            idx = order[b0 : b0 + tc.batch_size]
            clean = {k: v[idx] for k, v in train_data.items()}
            partner = None
            if partners is not None:
                pick = [partners[i][int(torch.randint(len(partners[i]), (1,), generator=gen))] for i in idx.tolist()]
                partner = train_data["angle"][pick]
            inputs = noisy(clean, tc, gen, kind, partner)
            state = None
            for t0, t1 in window_bounds(steps, tc.window, int(rng.integers(1, max(tc.window, 1) + 1))):
                loss, terms, state = window_loss(model, inputs, clean, t0, t1, state, tc.weights, kp_scale,
                                                 tc.keypoint_target_detached)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                if tc.clip_grad > 0:
                    torch.nn.utils.clip_grad_norm_(model.parameters(), tc.clip_grad)
                opt.step()
                state = detach_state(state)
                for k, v in terms.items():
                    sums[k] += v.item()
                sums["total"] += loss.item()
                count += 1
        train_terms = {k: v / count for k, v in sums.items()}
        score, held = score_of(model, held_data, train_data, tc)
        history.append({"epoch": epoch + 1, "episodes": len(order), "train": train_terms, "held_out": held})
        if score < best_loss:
            best_loss, best_epoch = score, epoch + 1
            save_checkpoint(out, checkpoint_at(epoch + 1, best_loss, held))
        if tc.candidate_every > 0 and ((epoch + 1) % tc.candidate_every == 0 or epoch + 1 == tc.epochs):
            save_checkpoint(candidates_dir(out) / f"epoch_{epoch + 1:05d}.pt", checkpoint_at(epoch + 1, score, held))
        if epoch + 1 == tc.epochs or time.perf_counter() - last_resume_save >= tc.resume_every_s:
            last_resume_save = time.perf_counter()
            atomic_torch_save({"identity": identity, "model": model.state_dict(), "optimizer": opt.state_dict(),
                               "numpy_rng": rng.bit_generator.state, "torch_rng": gen.get_state(),
                               "epoch": epoch + 1, "best_loss": best_loss, "best_epoch": best_epoch,
                               "history": history}, rpath)
        if bar is not None:
            bar.update(1)
            bar.set_postfix({**{k[:4]: f"{train_terms[k]:.4f}" for k in TERMS},
                             "held": f"{score:.4f}", "best": best_epoch})
    if bar is not None:
        bar.close()
    return TrainResult(out, best_epoch, best_loss, tc.epochs - start, time.perf_counter() - t_start,
                       peak_rss_mb(), history, tuple(list_candidates(out)))


def _resume_identity(identity: dict) -> dict:
    """What must match to resume: all but the epoch count (a run may be extended) and machine settings."""
    machine = ("epochs", "threads", "resume_every_s", "candidate_every", "candidate_init")
    given = {**asdict(TrainConfig()), **identity["train_config"]}  # keys added since: their defaults
    return {**identity, "train_config": {k: v for k, v in given.items() if k not in machine}}


def _progress(start: int, total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=start, unit="epoch", file=sys.stderr, dynamic_ncols=True)


def preset_configs(preset: str, variant: str = "full", epochs: int | None = None, seed: int = 0,
                   augment: bool = True, candidate_every: int | None = None) -> tuple[PolicyConfig, TrainConfig]:
    """A preset's configs with the command line's overrides (``augment=False``: no image augmentation)."""
    if preset not in PRESETS:
        raise UserError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
    cfg, tc = PRESETS[preset]
    cfg = replace(cfg, variant=variant)
    if epochs is not None:
        if epochs < 1:
            raise UserError(f"--epochs must be at least 1, got {epochs}")
        tc = replace(tc, epochs=epochs)
    if candidate_every is not None:
        if candidate_every < 0:
            raise UserError(f"--candidate-every must be 0 (none) or more epochs, got {candidate_every}")
        tc = replace(tc, candidate_every=candidate_every)
    if not augment:
        tc = replace(tc, **NO_AUGMENTATION)
    return cfg, replace(tc, seed=seed)


def given_flags(args, dests) -> dict:
    """The flags among ``dests`` (argparse dests) that the command line gave: dest -> value (a switch left off,
    or an option left at None, is not given)."""
    given = {dest: getattr(args, dest, None) for dest in dests}
    return {k: v for k, v in given.items() if v is not None and v is not False}


def network_overrides(args) -> dict:
    """The command line's changes to the preset's network: ``PolicyConfig`` field -> value (it checks them)."""
    return given_flags(args, ("angle_output", "temperature", "angle_horizon", "mask_centroid", "clock_ticks"))


# The command line's training flags: argparse dest -> the TrainConfig field it sets (it checks them).
TRAIN_FLAGS = {"angle_mix": "angle_mix", "angle_mix_partner": "angle_mix_partner", "lr_final": "lr_final",
               "input_noise": "vector_noise", "detach_keypoint_target": "keypoint_target_detached",
               "episodes_per_epoch": "episodes_per_epoch", "candidate_init": "candidate_init"}


def training_overrides(args) -> dict:
    """The command line's changes to the preset's training: argparse dest -> value."""
    return given_flags(args, TRAIN_FLAGS)


def flag_names(fields) -> str:
    return ", ".join("--" + k.replace("_", "-") for k in fields)


def train_from_args(args) -> TrainResult:
    """``dressing-console train --demos DIR --out CKPT [--variant] [--preset] [--epochs] [--seed] [--resume]
    [--no-augment] [--candidate-every K] [--init CKPT] [--temperature T] [--angle-horizon H] [--mask-centroid]
    [--clock-ticks N] [--angle-mix F] [--angle-mix-partner P] [--lr-final R] [--input-noise S] [--detach-keypoint-target]
    [--episodes-per-epoch N] [--candidate-init]``
    (closed-loop selection is added above, in console/selection.py)."""
    cfg, tc = preset_configs(args.preset, args.variant, args.epochs, args.seed, not args.no_augment,
                             args.candidate_every)
    network = network_overrides(args)
    try:
        cfg = replace(cfg, **network)
    except ValueError as exc:  # the config's own checks, named by the flags that were given
        raise UserError(f"{flag_names(network)}: {exc}") from None
    training = training_overrides(args)
    if "angle_mix_partner" in training and "angle_mix" not in training:
        raise UserError("--angle-mix-partner needs --angle-mix F")
    try:
        tc = replace(tc, **{TRAIN_FLAGS[k]: v for k, v in training.items()})
    except ValueError as exc:  # the config's own checks, named by the flags that were given
        raise UserError(f"{flag_names(training)}: {exc}") from None
    init = None
    if getattr(args, "init", None):
        from console.policy.checkpoint import load_checkpoint, resolve_checkpoint

        if network:
            raise UserError(f"{flag_names(network)} belong(s) to the network: with --init the checkpoint's own is kept")
        init = load_checkpoint(resolve_checkpoint(args.init))
        cfg = init.config
    elif tc.candidate_init:
        raise UserError("--candidate-init needs --init CKPT: without it there are no starting weights to keep")
    dataset = load_demos(args.demos, cfg)
    aug = tc.augmentation
    print(f"training {args.preset}/{cfg.variant} ({cfg.angle_output} angles) on {dataset.num_episodes} episodes x {dataset.num_steps} steps "
          f"({', '.join(sorted(set(dataset.mask_sources)))} masks), {tc.epochs} epochs, window "
          f"{tc.window or dataset.num_steps}, batch {tc.batch_size}, augmentation "
          f"{'off' if aug.off else asdict(aug)}", file=sys.stderr)
    if dataset.skipped:
        print(f"skipped {len(dataset.skipped)} unfinished or corrupted episode(s): {', '.join(dataset.skipped)}",
              file=sys.stderr)
    if init is not None:
        print(f"starting from {init.path} (its {cfg.variant} network, {cfg.angle_output} angles, and normaliser)",
              file=sys.stderr)
    res = train(cfg, dataset, args.out, tc, resume=args.resume, preset=args.preset, init=init)
    print(f"best held-out loss {res.best_loss:.5f} at epoch {res.best_epoch}; {res.wall_s / 60:.1f} min, "
          f"peak RSS {res.peak_rss_mb:.0f} MB; checkpoint {res.checkpoint}"
          + (f"; {len(res.candidates)} candidates in {candidates_dir(res.checkpoint)}" if res.candidates else ""))
    return res
