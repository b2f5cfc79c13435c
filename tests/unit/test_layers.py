"""The layers of ARCHITECTURE.md: imports only point down (or sideways within a layer).

Read from the source with ``ast`` (no import side effects); a new upward import fails here with the
file and the module it reaches for.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2] / "console"
RANK = {"ui": 6, "config": 5.5, "control": 5, "baselines": 4, "policy": 4, "perception": 4, "data": 3, "trials": 3, "sim": 2,
        "robot": 1}  # config.py: the typed defaults, built from the control layer's configs
# Wiring (picks backends, crosses every layer) and helpers every layer may use.
WIRING = {"app", "cli", "evaluate", "demos", "selection", "import_bag", "__main__"}
SHARED = {"errors", "threads", "assets"}
SIM_USERS = {"app", "cli", "evaluate", "demos", "selection"}  # and ui/scene.py, the sim's own Scene panel


def imports(path: Path) -> list[tuple[str, bool]]:
    """(module, for type checking only) of every absolute console import in the file."""
    tree = ast.parse(path.read_text(), str(path))
    typing_only = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING":
            typing_only.update(id(n) for child in node.body for n in ast.walk(child))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.module, id(node) in typing_only))
        elif isinstance(node, ast.Import):
            out.extend((alias.name, id(node) in typing_only) for alias in node.names)
    return [(m, t) for m, t in out if m == "console" or m.startswith("console.")]


def layer_of(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def test_no_import_runs_up_the_layers():
    bad = []
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT)
        here = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        if here in WIRING or here in SHARED:
            continue
        for module, typing_only in imports(path):
            there = layer_of(module)
            if there is None or there in SHARED:
                continue
            if there in WIRING:
                bad.append(f"{rel} imports the wiring module {module}")
            elif RANK[there] > RANK[here]:
                bad.append(f"{rel} ({here}) imports {module} ({there}), a layer above it")
            elif there == "sim" and here != "sim" and str(rel) != "ui/scene.py" and not typing_only:
                bad.append(f"{rel} imports {module}: only the wiring and the Scene panel use the simulator")
    assert not bad, "\n".join(bad)


def test_only_the_ui_imports_viser():
    users = {str(p.relative_to(ROOT)) for p in ROOT.rglob("*.py")
             if any(isinstance(n, (ast.Import, ast.ImportFrom)) and "viser" in ast.unparse(n).split()[1]
                    for n in ast.walk(ast.parse(p.read_text())))}
    assert {u for u in users if not u.startswith("ui/")} <= {"app.py"}, users  # app.py makes the server
