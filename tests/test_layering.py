"""DESIGN.md's import table, held on the source: who may import whom (lazy imports inside functions count too)."""

from __future__ import annotations

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: modules at wbc/'s top level that wire everything together
WIRING = {"cli", "demo", "trial", "insertion_trial", "campaign", "teleop", "replay", "__init__", "__main__"}
#: strategy-level modules at wbc/'s top level (they belong with the executive)
STRATEGY = {"insertion", "force_servo"}
FORBIDDEN = {
    "core": ("mujoco", "wbc.sim", "cv2", "wbc.executive", "wbc.moves", "wbc.perception", "py_trees"),
    "moves": ("mujoco", "wbc.sim", "wbc.executive", "py_trees"),
    "perception": ("mujoco", "wbc.sim", "wbc.executive", "wbc.moves"),
    "executive": ("mujoco", "wbc.sim"),
    "sim": ("wbc.executive", "wbc.moves", "wbc.insertion", "py_trees"),
}
PACKAGE_OF = {"tasks": "wbc.tasks", "constraints": "wbc.constraints", "sim": "wbc.sim"}


def layer(path: pathlib.Path) -> str:
    parts = path.relative_to(ROOT).parts
    if parts[0] in ("tasks", "constraints"):
        return "core"
    if parts[0] == "sim":
        return "sim"
    if len(parts) > 2:
        return {"moves": "moves", "perception": "perception", "executive": "executive"}.get(parts[1], "wiring")
    stem = path.stem
    if stem in STRATEGY:
        return "executive"
    return "wiring" if stem in WIRING or stem.startswith(("campaign", "teleop")) else "core"


def imports(path: pathlib.Path) -> set[str]:
    rel = path.relative_to(ROOT)
    package = PACKAGE_OF.get(rel.parts[0], ".".join(rel.with_suffix("").parts[:-1]))
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if node.level:
                base = package.split(".")
                if path.name != "__init__.py" or node.level > 1:
                    base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([mod] if mod else []))
            names.add(mod)
            names |= {f"{mod}.{a.name}" for a in node.names}
    return names


SOURCES = sorted(p for top in ("wbc", "tasks", "constraints", "sim") for p in (ROOT / top).rglob("*.py"))


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_follow_the_design_table(path):
    where = layer(path)
    bad = sorted(n for n in imports(path) for f in FORBIDDEN.get(where, ())
                 if n == f or n.startswith(f + "."))
    assert not bad, f"{path.relative_to(ROOT)} ({where}) imports {bad}"


def test_the_table_sees_the_layers():
    kinds = {layer(p) for p in SOURCES}
    assert {"core", "moves", "perception", "executive", "sim", "wiring"} <= kinds
    assert layer(ROOT / "wbc" / "executive" / "strategies.py") == "executive"
    assert layer(ROOT / "sim" / "poses.py") == "sim"
    # the reader resolves relative imports (so a forbidden one cannot hide behind a leading dot)
    assert any(n.startswith("wbc.executive") for n in imports(ROOT / "wbc" / "trial.py"))
