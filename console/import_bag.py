"""``dressing-console import-bag``: a lab's rosbags as demo episodes, segmented when prompts are given.

Wiring only: the import is ``console.data.rosbag``, the segmenting ``console.perception.imported``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from console.errors import UserError
from console.perception.depth import relative_inverse_depth
from console.perception.imported import CAMERA_DEPTH, load_prompt_file, recording_backends, segment_episode


def run_cli(args) -> int:
    """``dressing-console import-bag BAG... --profile torobo|FILE --out DIR [--prompts FILE] [--marker TOPIC]``."""
    from console.data.rosbag import describe, import_bag, plan_imports
    from console.robot.ros.profile import load_profile

    profile = load_profile(args.profile)
    out = Path(args.out)
    plans = plan_imports([Path(b) for b in args.bags], profile, out, marker=args.marker)
    prompts = None
    if args.prompts:
        file = load_prompt_file(args.prompts)
        prompts = [file.for_bag(p.bag, p.image_size, p.episode) for p in plans]  # every bag's clicks checked first
        needs_depth = [p.bag.name for p in plans if not any(s.role == "depth" for s in p.streams)]
        if needs_depth and args.depth in (None, CAMERA_DEPTH):
            raise UserError(f"{needs_depth[0]} has no camera depth topic: segment with --depth dam")
        segmenter, depth = recording_backends(args.segmenter, args.depth, sam2_model=args.sam2_model,
                                              dam_model=args.dam_model)
    for i, plan in enumerate(plans):
        result = import_bag(plan, profile, depth_signal=relative_inverse_depth)
        print(f"import-bag {i + 1}/{len(plans)}: {describe(result)}", flush=True)
        if prompts is not None:
            try:
                seg = segment_episode(result.episode, prompts[i], segmenter, depth)
            except UserError as err:
                raise UserError(f"{err} ({result.episode} is imported, unsegmented)") from None
            seen = ", ".join(f"{obj} in {100 * v:.0f}%" for obj, v in seg.visible.items())
            print(f"import-bag {i + 1}/{len(plans)}: segmented {seg.path.name} with {seg.segmenter} "
                  f"(depth {seg.depth}): {seen} of {seg.frames} frames", flush=True)
    if prompts is None:
        print(f"import-bag: {len(plans)} episode(s) in {out} are unsegmented; segment them in the console "
              f"(Record > Segment a recording) before training", file=sys.stderr)
    return 0
