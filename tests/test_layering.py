"""No module imports from a later layer (CONTRIBUTING.md, "Layout"): base < lattice < scene < env < multi
< render < agents < training < entry points. Every import statement counts, at module level or in a function."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "uav_mujoco"
LAYERS = ["base", "lattice", "scene", "env", "multi", "render", "agents", "training", "entry"]
BASE = {"errors", "atomic", "paths", "cli_help", "gl"}
ENTRY = {"export", "preview", "__init__"}


def layer_of(module: str) -> str:
    """The layer of ``uav_mujoco.<...>``: its subpackage, or base / entry for the top-level modules."""
    parts = module.split(".")[1:]
    if not parts or parts[0] in ENTRY:
        return "entry"
    if parts[0] in BASE:
        return "base"
    assert parts[0] in LAYERS, f"uav_mujoco.{parts[0]} is in no layer: add it to CONTRIBUTING.md and here"
    return parts[0]


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every uav_mujoco import in the file, relative ones resolved."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "uav_mujoco"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] == "uav_mujoco":
                # ``from uav_mujoco.env import rewards`` imports the module uav_mujoco.env.rewards
                out += [(node.lineno, target)] if target.count(".") >= 1 else [
                    (node.lineno, f"{target}.{a.name}") for a in node.names]  # fmt: skip
    return out


def violations() -> list[str]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        here = LAYERS.index(layer_of(module_name(path)))
        for line, target in imported(path):
            there = LAYERS.index(layer_of(target))
            if there > here:
                found.append(
                    f"{path.relative_to(PACKAGE.parent)}:{line} imports {target} ({LAYERS[there]} > {LAYERS[here]})"
                )
    return found


def test_no_module_imports_from_a_later_layer():
    assert not violations(), "\n".join(violations())


def test_the_layers_hold_the_package_and_few_modules_stay_at_the_top():
    top = sorted(p.stem for p in PACKAGE.glob("*.py"))
    assert set(top) == BASE | ENTRY, top
    assert len(top) <= 8 and sum(1 for p in PACKAGE.iterdir() if (p / "__init__.py").exists()) >= 4


def test_no_module_or_script_is_over_400_lines():
    root = PACKAGE.parent
    files = [*PACKAGE.rglob("*.py"), *(root / "training").glob("*.py"), *(root / "benchmarks").glob("*.py")]
    long = {str(p.relative_to(root)): n for p in files if (n := len(p.read_text().splitlines())) > 400}
    assert not long, long
