"""The policy worker: loads one checkpoint and answers observation -> action over its stdin/stdout.

Run as a plain script by the Python of its backend's environment:

    .venv-lerobot/bin/python console/baselines/worker.py --backend lerobot --checkpoint DIR
    .venv/bin/python         console/baselines/worker.py --backend console --checkpoint FILE

It imports numpy, the protocol next to it and the policy library of its backend (lerobot, or our own
``console`` package), nothing else of the console. The protocol owns file descriptor 1: whatever a
library prints goes to stderr. The worker exits on ``bye`` or when its stdin closes (the console went
away), so it never outlives the console.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
import traceback
from pathlib import Path

import numpy as np

if __package__:
    from console.baselines import protocol as P
else:  # a plain script under another Python: the protocol is the file next to this one
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import protocol as P  # noqa: E402

BACKENDS = ("console", "lerobot")


class ConsoleBackend:
    """One of our checkpoints through our own runner (lets the tests run the protocol without lerobot)."""

    backend = "console"

    def __init__(self, checkpoint: str):
        from console.policy.checkpoint import load_checkpoint, resolve_checkpoint
        from console.policy.runner import PolicyObservation, PolicyRunner

        path = resolve_checkpoint(checkpoint)
        self.name = path.name
        self._observation = PolicyObservation
        self.runner = PolicyRunner(load_checkpoint(path))
        objects = 2  # sock, foot
        self.observation = {
            "masked_depth": P.spec_of([objects, None, None], "float32"),
            "masks": P.spec_of([objects, None, None], "bool"),
            "rgb": P.spec_of([None, None, 3], "uint8"),
            "q_arm": P.spec_of([14], "float32"),
            "tau_arm": P.spec_of([14], "float32"),
            "tactile": P.spec_of([2], "float32"),
        }
        self.action = P.spec_of([14], "float32")

    def reset(self) -> None:
        self.runner.reset()

    def step(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        out = self.runner.step(self._observation(**obs))
        return {"q_arm_next": np.asarray(out.q_arm_next, np.float32),
                "keypoints_now": np.asarray(out.keypoints_now, np.float32),
                "keypoints_next": np.asarray(out.keypoints_next, np.float32)}


class LeRobotBackend:
    """A LeRobot checkpoint folder (``pretrained_model``: config.json, model.safetensors and the
    pre/post-processor files lerobot-train writes) through LeRobot's own policy classes and processors.
    ``select_action`` does what LeRobot does at inference: ACT's action queue (or its temporal
    ensembling when the config sets ``temporal_ensemble_coeff``), Diffusion Policy's observation and
    action queues."""

    backend = "lerobot"

    def __init__(self, checkpoint: str):
        import torch
        from lerobot.configs.policies import PreTrainedConfig
        from lerobot.policies.factory import get_policy_class, make_pre_post_processors

        folder = Path(checkpoint)
        self.name = f"lerobot:{folder.name}"
        self.torch = torch
        torch.set_num_threads(max(1, int(os.environ.get("DRESSING_WORKER_THREADS", "1"))))
        config = PreTrainedConfig.from_pretrained(folder)
        config.device = "cpu" if not torch.cuda.is_available() else config.device
        self.policy = get_policy_class(config.type).from_pretrained(folder, config=config)
        self.policy.eval()
        self.device = torch.device(config.device)
        self.pre, self.post = make_pre_post_processors(config, pretrained_path=str(folder),
                                                       preprocessor_overrides={"device_processor": {
                                                           "device": config.device}})
        images = [k for k in config.input_features if k.startswith("observation.images.")]
        if len(images) != 1:
            raise ValueError(f"the checkpoint reads cameras {images}; the console has one RGB camera")
        self.image_key = images[0]
        c, h, w = config.input_features[self.image_key].shape
        self.image_hw = (h, w)
        state = config.input_features.get("observation.state")
        if state is None or tuple(state.shape) != (30,):
            got = None if state is None else list(state.shape)
            raise ValueError(f"observation.state has shape {got}; ours is 30 (14 angles, 14 torques, 2 thumbs)")
        self.observation = {  # any camera size of the trained aspect ratio, resized as our policy does
            "rgb": P.spec_of([None, None, c], "uint8"),
            "q_arm": P.spec_of([14], "float32"),
            "tau_arm": P.spec_of([14], "float32"),
            "tactile": P.spec_of([2], "float32"),
        }
        self.action = P.spec_of(list(config.output_features["action"].shape), "float32")

    def reset(self) -> None:
        self.policy.reset()

    def step(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        torch = self.torch
        state = np.concatenate([obs["q_arm"], obs["tau_arm"], obs["tactile"]]).astype(np.float32)
        image = torch.from_numpy(np.array(obs["rgb"])).permute(2, 0, 1).float() / 255.0  # a writable copy
        (h, w), got = self.image_hw, tuple(image.shape[1:])
        if got != (h, w):
            if abs(got[0] * w - got[1] * h) > max(h, w):  # more than a pixel off the trained aspect
                raise ValueError(f"camera {got[1]}x{got[0]} has another aspect ratio than the trained {w}x{h}")
            image = torch.nn.functional.interpolate(image[None], size=(h, w), mode="area")[0]
        batch = {"observation.state": torch.from_numpy(state)[None], self.image_key: image[None],
                 "task": ["put the sock on the person's foot"]}
        with torch.inference_mode():
            action = self.post(self.policy.select_action(self.pre(batch)))
        return {"q_arm_next": action.reshape(-1).float().cpu().numpy()}


def load_backend(name: str, checkpoint: str):
    return ConsoleBackend(checkpoint) if name == "console" else LeRobotBackend(checkpoint)


def check_observation(declared: dict, arrays: dict[str, np.ndarray]) -> str | None:
    """Why the step's arrays do not match the hello (None when they do)."""
    for name, spec in declared.items():
        if name not in arrays:
            return f"observation {name!r} missing"
        arr = arrays[name]
        if not P.shape_fits(spec["shape"], arr.shape) or arr.dtype.name != spec["dtype"]:
            return f"observation {name!r} is {arr.dtype.name}{list(arr.shape)}, the policy reads {spec}"
    return None


def serve(in_fd: int, out_fd: int, backend, load_error: str | None, delay_s: float, delay_after: int) -> int:
    """Answer messages until ``bye`` or a closed stdin."""
    steps = 0
    while True:
        try:
            msg = P.read_message(in_fd)
        except P.PeerClosed:
            return 0
        kind = msg.type
        if kind == "hello":
            if load_error is not None:
                reply = P.Message("error", {"message": load_error})
            elif msg.fields.get("protocol") != P.PROTOCOL_VERSION:
                reply = P.Message("error", {"message": f"the console speaks protocol {msg.fields.get('protocol')}"
                                                       f", this worker {P.PROTOCOL_VERSION}"})
            else:
                reply = P.Message("hello", {"protocol": P.PROTOCOL_VERSION, "policy": backend.name,
                                            "backend": backend.backend, "observation": backend.observation,
                                            "action": backend.action, "pid": os.getpid()})
        elif load_error is not None:
            reply = P.Message("error", {"message": load_error})
        elif kind == "reset":
            backend.reset()
            reply = P.Message("ok")
        elif kind == "step":
            problem = check_observation(backend.observation, msg.arrays)
            if problem is not None:
                reply = P.Message("error", {"message": problem, "seq": msg.fields.get("seq")})
            else:
                t0 = time.perf_counter()
                try:
                    arrays = backend.step({k: msg.arrays[k] for k in backend.observation})
                except Exception as err:  # the console holds and shows this line
                    traceback.print_exc()
                    reply = P.Message("error", {"message": f"step failed: {type(err).__name__}: {err}",
                                                "seq": msg.fields.get("seq")})
                else:
                    steps += 1
                    if delay_s and steps > delay_after:
                        time.sleep(delay_s)  # test-only: a worker that answers late
                    reply = P.Message("action", {"seq": msg.fields.get("seq"),
                                                 "latency_ms": (time.perf_counter() - t0) * 1e3}, arrays)
        elif kind == "bye":
            P.write_message(out_fd, P.Message("ok"))
            return 0
        else:
            reply = P.Message("error", {"message": f"unknown message type {kind!r}"})
        P.write_message(out_fd, reply)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", choices=BACKENDS, required=True)
    parser.add_argument("--checkpoint", required=True)
    parser.add_argument("--test-delay-ms", type=float, default=0.0, help="tests only: answer each step late")
    parser.add_argument("--test-delay-after", type=int, default=0, help="tests only: ... after this many steps")
    args = parser.parse_args(argv)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the console's to handle; we end with our stdin
    out_fd = os.dup(1)  # the protocol's; fd 1 now points at stderr, for any library's prints
    os.dup2(2, 1)
    backend, load_error = None, None
    try:
        backend = load_backend(args.backend, args.checkpoint)
    except Exception as err:  # answered to the hello: the console shows it as one line
        if type(err).__name__ != "UserError":  # a user's mistake needs no traceback
            traceback.print_exc()
        load_error = f"cannot load {args.backend} checkpoint {args.checkpoint}: {type(err).__name__}: {err}"
    return serve(0, out_fd, backend, load_error, args.test_delay_ms / 1e3, args.test_delay_after)


if __name__ == "__main__":
    sys.exit(main())
