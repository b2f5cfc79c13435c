"""Speed measurements behind ``dressing-console bench NAME --json``.

Each module has ``run(args) -> dict`` with flat ``<what>_<unit>`` keys (ARCHITECTURE.md); the
dispatcher prints that dict as one JSON object on the last line of stdout. Benchmarks report;
they never assert timings.
"""

from __future__ import annotations

import importlib
import json
import os
import platform
import sys


def run_cli(args) -> int:
    module = importlib.import_module(f"benchmarks.{args.what}")
    result = module.run(args)
    result.setdefault("machine", f"{platform.machine()} {os.cpu_count()} cpu, load {os.getloadavg()[0]:.2f}")
    if args.json:
        print(json.dumps(result), flush=True)
    else:
        width = max(len(k) for k in result)
        for key, value in result.items():
            print(f"{key:<{width}}  {value}")
    sys.stdout.flush()
    return 0
