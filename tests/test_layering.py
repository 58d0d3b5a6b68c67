"""DESIGN.md's import table, held on the source: who may import whom, by folder (lazy imports inside functions count
too; imports under ``if TYPE_CHECKING:`` do not), no import circles, and wbc/'s root holding only its entry points."""

from __future__ import annotations

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: the layer of each folder of wbc/ (and of the three top-level packages mapped into it)
FOLDERS = {"geometry": "geometry", "model": "model", "control": "control", "moves": "moves",
           "perception": "perception", "executive": "executive", "trials": "wiring", "campaign": "wiring",
           "teleop": "wiring", "tasks": "tasks", "constraints": "constraints", "sim": "sim"}
#: modules at wbc/'s root: the leaves every layer may import, and the entry points (wiring)
LEAVES = {"errors", "robot_interface", "lazy_exports", "settings"}
ENTRY = {"__init__", "__main__", "cli"}
#: the layers each layer may import besides itself and the leaves (DESIGN.md "Who may import whom")
BELOW = {
    "geometry": set(),
    "model": {"geometry"},
    "tasks": {"model", "geometry"},
    "constraints": {"model", "geometry"},
    "control": {"tasks", "constraints", "model", "geometry"},
    "moves": {"control", "tasks", "constraints", "model", "geometry"},
    "perception": {"geometry"},
    "executive": {"moves", "perception", "control", "tasks", "constraints", "model", "geometry"},
    "sim": {"model", "geometry"},
    "leaf": set(),
}
#: third-party packages a layer may not import
EXTERNAL = {"geometry": ("mujoco", "cv2", "pinocchio", "py_trees"), "model": ("cv2", "py_trees"),
            "tasks": ("mujoco", "cv2", "py_trees"), "constraints": ("mujoco", "cv2", "py_trees"),
            "control": ("mujoco", "cv2", "py_trees"), "moves": ("mujoco", "cv2", "py_trees"),
            "perception": ("mujoco", "py_trees"), "executive": ("mujoco",), "sim": ("py_trees",),
            "leaf": ("mujoco", "cv2", "py_trees")}


def module_name(path: pathlib.Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[0] in ("tasks", "constraints", "sim"):
        parts = ["wbc"] + parts
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def layer_of(module: str) -> str | None:
    """The layer of an absolute module name inside wbc (None outside it)."""
    parts = module.split(".")
    if parts[0] != "wbc":
        return None
    if len(parts) == 1 or parts[1] in ENTRY:
        return "wiring"
    if parts[1] in FOLDERS:
        return FOLDERS[parts[1]]
    if parts[1] in LEAVES:
        return "leaf"
    return "unplaced"


SOURCES = sorted(p for top in ("wbc", "tasks", "constraints", "sim") for p in (ROOT / top).rglob("*.py")
                 if "build" not in p.parts)
MODULES = {module_name(p): p for p in SOURCES}


def _type_checking_lines(tree: ast.AST) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for sub in node.body:
                lines |= set(range(sub.lineno, (sub.end_lineno or sub.lineno) + 1))
    return lines


def imports(path: pathlib.Path) -> set[str]:
    """Absolute names that ``path`` imports (``from M import N`` as M.N when that is a module, else M)."""
    tree = ast.parse(path.read_text(), str(path))
    skip = _type_checking_lines(tree)
    me = module_name(path).split(".")
    package = me if path.name == "__init__.py" else me[:-1]
    names: set[str] = set()
    for node in ast.walk(tree):
        if getattr(node, "lineno", None) in skip:
            continue
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                mod = ".".join(base + ([mod] if mod else []))
            subs = {f"{mod}.{a.name}" for a in node.names} & set(MODULES)
            names |= subs or {mod}
    return names - {"wbc"}


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_follow_the_design_table(path):
    mine = layer_of(module_name(path))
    assert mine != "unplaced", f"{path.relative_to(ROOT)} is in no layer folder of DESIGN.md"
    allowed = BELOW.get(mine)
    bad = []
    for name in sorted(imports(path)):
        if name.split(".")[0] in EXTERNAL.get(mine, ()):
            bad.append(name)
        theirs = layer_of(name)
        if allowed is not None and theirs is not None and theirs not in allowed | {mine, "leaf"}:
            bad.append(f"{name} ({theirs})")
    assert not bad, f"{path.relative_to(ROOT)} ({mine}) imports {bad}"


def test_no_import_circles():
    edges: dict[str, set[str]] = {}
    for mod, path in MODULES.items():
        targets = set()
        for name in imports(path):
            parts = name.split(".")
            while parts and ".".join(parts) not in MODULES:
                parts.pop()
            target = ".".join(parts)
            if target and target != mod and MODULES[target].name != "__init__.py":
                targets.add(target)
        edges[mod] = targets
    # a circle is a module that reaches itself (depth-first search from each module)
    circles = []
    for start in sorted(edges):
        seen, stack = set(), [start]
        while stack:
            for nxt in edges.get(stack.pop(), ()):
                if nxt == start:
                    circles.append(start)
                    stack = []
                    break
                if nxt not in seen:
                    seen.add(nxt)
                    stack.append(nxt)
    assert not circles, f"modules in an import circle: {circles}"


def test_the_root_holds_only_the_entry_points():
    root = sorted(p.stem for p in (ROOT / "wbc").glob("*.py"))
    assert set(root) <= ENTRY | LEAVES, f"modules at wbc/'s root outside DESIGN.md's list: {set(root) - ENTRY - LEAVES}"
    assert len(root) <= 8


def test_no_file_holds_several_concepts():
    big = {str(p.relative_to(ROOT)): n for p in SOURCES if (n := len(p.read_text().splitlines())) > 600}
    assert not big, f"files over 600 lines (split them by concept): {big}"


def test_the_table_sees_the_layers():
    kinds = {layer_of(m) for m in MODULES}
    assert {"geometry", "model", "control", "tasks", "constraints", "moves", "perception", "executive", "sim",
            "wiring", "leaf"} <= kinds
    assert layer_of("wbc.executive.strategies") == "executive"
    assert layer_of("wbc.sim.poses") == "sim"
    # the reader resolves relative imports, so a forbidden one cannot hide behind a leading dot
    tree_imports = imports(ROOT / "wbc" / "trials" / "strategy_trial.py")
    assert any(n.startswith("wbc.executive") for n in tree_imports)
