"""The ``dressing-console`` command line (names fixed by ARCHITECTURE.md).

Each subcommand is implemented by a ``run_cli(args) -> int`` function in the module that owns the
work; this file only declares the arguments and imports that module when the subcommand runs, so
``--help`` and light commands never pay for torch or transformers.
A ``UserError`` anywhere becomes one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from console.errors import UserError

BENCHES = ("loop", "sim", "perception", "policy", "stream", "evaluate", "ros", "worker")


def float_list(text: str) -> list[float]:
    """Parse ``"30,40,50"``."""
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def str_list(text: str) -> list[str]:
    return [x.strip() for x in text.split(",") if x.strip()]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="dressing-console", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    # --- serve ------------------------------------------------------------------------------
    s = sub.add_parser("serve", help="start the operator console")
    s.set_defaults(module="console.app")
    s.add_argument("--robot", default="sim", choices=["sim", "ros"], help="robot backend")
    s.add_argument("--ros-transport", default="rosbridge", choices=["rosbridge", "dds"],
                   help="--robot ros: rosbridge (the robot runs rosbridge_server; ROS 1 or 2) or dds (ROS 2 directly)")
    s.add_argument("--ros-url", default=None,
                   help="--robot ros: ws://HOST:9090 (rosbridge) or dds://DOMAIN (dds, default $ROS_DOMAIN_ID or 0)")
    s.add_argument("--robot-profile", default="torobo", help="--robot ros: 'torobo' or a TOML robot profile")
    s.add_argument("--read-only", action="store_true",
                   help="--robot ros: connect, show and record, never publish a command")
    s.add_argument("--host", default="127.0.0.1")
    s.add_argument("--port", type=int, default=8080)
    s.add_argument("--urdf", default=None, help="a manufacturer URDF (same joint names) instead of ours")
    s.add_argument("--data", default="sessions", help="data root (demos, trials, models, console.sqlite)")
    s.add_argument("--policy", default="shipped", help="checkpoint to load for autonomous runs, or 'shipped'")
    s.add_argument("--segmenter", default="builtin", choices=["builtin", "sam2", "oracle"])
    s.add_argument("--depth", default="sim", choices=["sim", "dam"])
    s.add_argument("--sam2-model", default="facebook/sam2.1-hiera-tiny", help="model id or local folder")
    s.add_argument("--dam-model", default="depth-anything/Depth-Anything-V2-Small-hf", help="id or folder")
    s.add_argument("--camera", default=None, help="OpenCV camera: device index, stream URL or video file")
    s.add_argument("--passcode", default=None, help="at least 12 characters (or $CONSOLE_PASSCODE); a non-local "
                   "--host without one gets a random one, printed with the URL")
    s.add_argument("--study-observers", action="store_true",
                   help="observers may also download the report and see participant details (default: controller only)")
    s.add_argument("--config", default=None, help="TOML file overriding console defaults")

    # --- demos ------------------------------------------------------------------------------
    d = sub.add_parser("demos", help="write scripted-expert demonstrations from the simulator")
    d.set_defaults(module="console.demos")
    d.add_argument("--count", type=int, default=12)
    d.add_argument("--out", required=True)
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--image-size", type=int, default=128, help="camera width in px (height = 3/4)")
    d.add_argument("--ticks", type=int, default=210)
    d.add_argument("--masks", default="builtin", choices=["builtin", "oracle"],
                   help="builtin: the console's segmenter, each object auto-clicked once in clear view, tracking (the "
                   "masks a policy sees online; default); oracle: the renderer's exact masks")
    d.add_argument("--perturb", type=float, default=0.0, metavar="RAD",
                   help="execute the expert's commands with smooth joint noise of this std (rad), recording the "
                   "expert's own command as the label (DART): demos that show the way back to the path (default 0)")
    d.add_argument("--policy", default=None, metavar="CKPT",
                   help="labelled rollouts (DAgger): this checkpoint ('shipped' or a path) drives the arms, blended "
                   "with the expert, and the expert's command is recorded as the label")
    d.add_argument("--expert-weight", type=float, default=0.5, metavar="W",
                   help="with --policy: the expert's share of the executed command, 0-1 (default 0.5)")
    d.add_argument("--opening", default="foot", choices=["foot", "sock"],
                   help="how wide the expert opens the sock: foot, a margin over this foot's need (default); sock, "
                   "the sock's working width on every foot (docs/sim.md \"The demos' opening\")")
    d.add_argument("--placement", default="mark", choices=["mark", "spread"],
                   help="where the foot is put down: mark, the heel on the footrest's mark (default); spread, the heel "
                   "up to 6 cm nearer the robot or 2 cm further away, so the 19 cm foot's toes reach where larger feet's are")

    # --- train ------------------------------------------------------------------------------
    t = sub.add_parser("train", help="train the policy on demonstration episodes")
    t.set_defaults(module="console.selection")
    t.add_argument("--demos", default=None, help="folder of demonstration episodes (required unless --average)")
    t.add_argument("--out", required=True)
    t.add_argument("--variant", default="full", choices=["full", "no_dam", "no_sknet", "no_hlstm", "no_sam_dam"])
    t.add_argument("--preset", default="default", choices=["default", "paper", "tiny"])
    t.add_argument("--epochs", type=int, default=None)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--resume", action="store_true")
    t.add_argument("--no-augment", action="store_true", help="no mask/depth augmentation of the images")
    t.add_argument("--angle-output", default=None, choices=["absolute", "delta", "hybrid", "reference"],
                   help="what the angle head predicts: the next angles, the step from the measured angle, both, or "
                   "the next angles less the demos' mean at that tick (default: the preset's)")
    t.add_argument("--temperature", type=float, default=None, metavar="T",
                   help="the spatial softmax's temperature (default: the preset's 1e-4, at which a new network's "
                   "attention puts 0.99 of each map on one cell: a near arg-max; docs/policy.md)")
    t.add_argument("--angle-horizon", type=int, default=None, metavar="H",
                   help="the angle head predicts the target H ticks ahead and the arm's target moves 1/H of the way "
                   "there each tick (default: the preset's 1, the paper's next step)")
    t.add_argument("--mask-centroid", action="store_true",
                   help="give the LSTM each mask's centre and mean depth as one more keypoint per object")
    t.add_argument("--clock-ticks", type=int, default=None, metavar="N",
                   help="the angle LSTM also reads the run's clock, min(tick, N) / N (default: none, the paper's); "
                   "N the demos' length, e.g. 210")
    t.add_argument("--angle-mix", type=float, default=None, metavar="F",
                   help="while training, pull each episode's angle input toward another episode's by up to F "
                   "(0-1), so the camera, not the recorded angles, must say which demo this is (docs/policy.md)")
    t.add_argument("--angle-mix-partner", default=None, choices=["batch", "other_angle"],
                   help="whose angles the mix pulls toward: another episode of the batch (default) or one at "
                   "another foot angle, of the same seed when there is one")
    t.add_argument("--lr-final", type=float, default=None, metavar="R",
                   help="decay Adam's rate by a cosine from the preset's to R over the epochs (default: constant)")
    t.add_argument("--input-noise", type=float, default=None, metavar="S",
                   help="std of the Gaussian noise on the normalised angle, torque and tactile inputs while "
                   "training (default: the preset's 0.1; docs/policy.md measured 0.02)")
    t.add_argument("--episodes-per-epoch", type=int, default=None, metavar="N",
                   help="draw N episodes afresh for each epoch (default: all), so a fine-tune on aggregated "
                   "rollouts costs the same every round")
    t.add_argument("--detach-keypoint-target", action="store_true",
                   help="the keypoint term does not pull the encoder's keypoints toward the predicted ones")
    t.add_argument("--init", default=None, metavar="CKPT",
                   help="start from this checkpoint's weights, network and normaliser ('shipped' or a path): "
                   "fine-tune it, e.g. on demos plus labelled rollouts (demos --policy)")
    t.add_argument("--candidate-every", type=int, default=None, metavar="K",
                   help="save a candidate checkpoint every K epochs (default: the preset's; 0: none)")
    t.add_argument("--candidate-init", action="store_true",
                   help="with --init: the starting weights are candidate epoch 0 too, so --select-by-rollouts keeps "
                   "the input when no fine-tuned epoch dresses or inserts more")
    t.add_argument("--select-by-rollouts", type=int, default=None, metavar="N",
                   help="keep the candidate that dresses best in N closed-loop rollouts per training angle on "
                   "validation seeds (from 10000), not the best held-out loss")
    t.add_argument("--select-segmenter", default="builtin", choices=["builtin", "oracle"],
                   help="the masks of the selection rollouts (default: the console's builtin segmenter)")
    t.add_argument("--select-ticks", type=int, default=300, help="control ticks per selection rollout")
    t.add_argument("--workers", type=int, default=1, help="worker processes for the selection rollouts")
    t.add_argument("--average", type=str_list, default=None, metavar="CKPT,CKPT,...",
                   help="train nothing: write the average of these checkpoints' weights to --out (fine-tunes of "
                   "one another, e.g. a DAgger chain's last rounds; docs/policy.md)")

    # --- evaluate ---------------------------------------------------------------------------
    e = sub.add_parser("evaluate", help="closed-loop success rates in the simulator")
    e.set_defaults(module="console.evaluate")
    e.add_argument("--policy", required=True, help="'expert', 'shipped' or a checkpoint file")
    e.add_argument("--trials", type=int, default=None,
                   help="trials (seeds) per condition (default 2), or per background group with --cohort (default 5)")
    e.add_argument("--foot-lengths", type=float_list, default=None, help="cm (default 19)")
    e.add_argument("--angles", type=float_list, default=None, help="deg (default 30,40,50)")
    e.add_argument("--backgrounds", type=str_list, default=None, help="(default known)")
    e.add_argument("--cohort", default=None, help="a simulated cohort ('paper': 10 participants, known and "
                   "unknown backgrounds) instead of the grid of --foot-lengths/--angles/--backgrounds")
    e.add_argument("--segmenter", default="oracle", choices=["builtin", "oracle"])
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--ticks", type=int, default=300, help="control ticks per episode (the paper's 300)")
    e.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores; 1: this process)")
    e.add_argument("--ray", default=None, metavar="ADDRESS",
                   help="run the episodes on a Ray cluster ('local' starts one here; needs the 'cluster' extra)")
    e.add_argument("--out", default=None, help="folder for the paper's tables (markdown, CSV, PNG)")
    e.add_argument("--json", action="store_true")

    # --- report / export --------------------------------------------------------------------
    r = sub.add_parser("report", help="paper-style tables, statistics and figures from logged trials")
    r.set_defaults(module="console.trials.report")
    r.add_argument("--data", default="sessions")
    r.add_argument("--out", required=True)

    x = sub.add_parser("export", help="export demos (and trials) for other tools")
    x.set_defaults(module="console.data.lerobot")
    x.add_argument("format", choices=["lerobot"])
    x.add_argument("--data", default="sessions")
    x.add_argument("--out", required=True)
    x.add_argument("--include-trials", action="store_true")
    x.add_argument("--video", action="store_true", help="the camera as AV1 video (LeRobot's default), not PNG")

    # --- import-bag -------------------------------------------------------------------------
    ib = sub.add_parser("import-bag", help="ROS 1 .bag / rosbag2 (sqlite3, MCAP) recordings as demo episodes")
    ib.set_defaults(module="console.import_bag")
    ib.add_argument("bags", nargs="+", metavar="BAG", help="a .bag file, a rosbag2 folder or an .mcap file")
    ib.add_argument("--profile", required=True, help="robot profile: 'torobo' or a TOML file (topics per signal)")
    ib.add_argument("--out", required=True, help="episode folder, e.g. sessions/demos")
    ib.add_argument("--prompts", default=None, help="JSON/TOML clicks (px) of the sock and the foot on the first "
                    "frame: segment the episodes now (else they stay unsegmented)")
    ib.add_argument("--segmenter", default="builtin", choices=["builtin", "sam2"], help="with --prompts")
    ib.add_argument("--sam2-model", default=None, help="with --segmenter sam2: model id or local folder")
    ib.add_argument("--depth", default=None, choices=["camera", "dam"],
                    help="with --prompts: the bag's aligned depth (default when it has one) or Depth Anything")
    ib.add_argument("--dam-model", default=None, help="with --depth dam: model id or local folder")
    ib.add_argument("--marker", default=None, metavar="TOPIC", help="one episode per take marked on this topic "
                    "(std_msgs/Bool true while a take runs, or std_msgs/String start/stop)")

    # --- baselines --------------------------------------------------------------------------
    bl = sub.add_parser("baselines", help="ACT and Diffusion Policy through LeRobot, in its own environment")
    bl.set_defaults(module="console.baselines.train")
    bsub = bl.add_subparsers(dest="action", required=True, metavar="ACTION")
    bsub.add_parser("setup", help="build .venv-lerobot (needs Python >= 3.12; downloads several GB)")
    bt = bsub.add_parser("train", help="train ACT or Diffusion Policy on demos with lerobot-train")
    bt.add_argument("policy", choices=["act", "diffusion"])
    bt.add_argument("--demos", required=True)
    bt.add_argument("--out", required=True, help="new folder for the LeRobot checkpoint (--policy lerobot:DIR)")
    bt.add_argument("--steps", type=int, default=2000)
    bt.add_argument("--batch-size", type=int, default=8)
    bt.add_argument("--device", default="auto", help="auto (cuda when there is a GPU), cpu or cuda")
    bt.add_argument("--size", default="small", choices=["small", "lerobot"],
                    help="small: networks a CPU can train; lerobot: LeRobot's default sizes")
    bt.add_argument("--pretrained-backbone", action="store_true",
                    help="start from ImageNet ResNet weights (downloaded by torchvision: needs the network)")
    bt.add_argument("--temporal-ensemble", type=float, default=None, metavar="COEFF",
                    help="ACT: predict a chunk every tick and average them (ACT's paper: 0.01)")

    # --- bench ------------------------------------------------------------------------------
    b = sub.add_parser("bench", help="speed measurements, one JSON object on the last line")
    b.set_defaults(module="benchmarks")
    b.add_argument("what", choices=BENCHES)
    b.add_argument("--json", action="store_true")
    b.add_argument("--seconds", type=float, default=10.0, help="how long to measure (loop, stream, ros)")
    b.add_argument("--segmenter", choices=["builtin", "sam2", "oracle"], help="loop: the segmenter to run")
    b.add_argument("--sam2-model", help="loop: SAM2 hub id or local folder")
    b.add_argument("--depth", choices=["sim", "dam"], help="loop: the depth backend")
    b.add_argument("--dam-model", help="loop: Depth Anything hub id or local folder")
    b.add_argument("--policy", help="loop: checkpoint to run autonomously (default: shipped); worker: also a lerobot:DIR")
    b.add_argument("--workers", type=int, default=2, help="evaluate: the parallel run's worker processes")
    b.add_argument("--episodes", type=int, default=8, help="evaluate: episodes per measured run")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        module = importlib.import_module(args.module)
        return int(module.run_cli(args) or 0)
    except UserError as err:
        print(f"dressing-console {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
