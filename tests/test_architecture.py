"""The shape of the house: one room per concern, imports running one way, no cycles.

Walks every module of the package with ``ast`` (module-level and function-level
imports alike) and fails on an arrow that runs back up.  The order, bottom to
top, is the README's: model < models < derive < emit < build < simulate <
analysis < sweep < paper < cli.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "codegen"
CSRC = PKG.parent / "csrc"

#: rank of each room; a module may import its own room and rooms of lower rank only
RANKS = {
    "model": 0, "outputs": 0, "startup": 0,
    "models": 1,
    "derive": 2,
    "emit": 3,
    "build": 4,
    "simulate": 5,
    "analysis": 6,
    "sweep": 7,
    "paper": 8,
    "cli": 9,
    "__init__": 10, "__main__": 10,
}
#: what the run-time rooms may take from the build room (no SymPy, no CMake on their paths)
RUNTIME_BUILD_MODULES = {"codegen.build.extension", "codegen.build.compile"}
RUNTIME_ROOMS = {"simulate", "analysis", "sweep", "paper"}
SYMBOLIC = {"sympy", "casadi", "jinja2"}


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__" and len(parts) > 1:
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _room(module: str) -> str:
    parts = module.split(".")
    return "__init__" if len(parts) == 1 else parts[1]


def _imports(module: str, path: Path) -> list[tuple[str, int]]:
    """Absolute names of every ``codegen`` module or third-party package imported, with line numbers."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    base = module.split(".") if is_pkg else module.split(".")[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parent = base[:len(base) - node.level + 1]
                target = ".".join(parent + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.append((target, node.lineno))
            # ``from . import x`` / ``from .pkg import mod``: the submodules themselves
            for a in node.names:
                if f"{target}.{a.name}" in MODULES:
                    out.append((f"{target}.{a.name}", node.lineno))
    return out


def _module_level_internal(module: str, path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    is_pkg = path.name == "__init__.py"
    base = module.split(".") if is_pkg else module.split(".")[:-1]
    out = set()
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.level:
            parent = base[:len(base) - node.level + 1]
            target = ".".join(parent + ([node.module] if node.module else []))
            if target in MODULES:
                out.add(target)
            for a in node.names:
                if f"{target}.{a.name}" in MODULES:
                    out.add(f"{target}.{a.name}")
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name in MODULES}
    return out


def test_every_module_belongs_to_a_room():
    assert len(MODULES) > 40
    rooms = {_room(m) for m in MODULES}
    assert rooms <= set(RANKS), f"modules outside the known rooms: {sorted(rooms - set(RANKS))}"
    for room in ("models", "derive", "emit", "build", "simulate", "analysis", "sweep", "paper", "cli"):
        init = PKG / room / "__init__.py"
        doc = ast.get_docstring(ast.parse(init.read_text()))
        assert doc, f"codegen/{room}/__init__.py needs a docstring saying what the room owns"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_run_one_way(module):
    room = _room(module)
    bad = []
    for target, line in _imports(module, MODULES[module]):
        if not (target == "codegen" or target.startswith("codegen.")):
            continue
        troom = _room(target)
        if troom not in RANKS:
            bad.append(f"line {line}: {target} (unknown room)")
        elif RANKS[troom] > RANKS[room]:
            bad.append(f"line {line}: {target} ({troom} is above {room})")
        elif room in RUNTIME_ROOMS and troom == "build" and target not in RUNTIME_BUILD_MODULES:
            bad.append(f"line {line}: {target} (run time takes only the extension loader from build)")
    assert not bad, f"{module} imports upwards:\n  " + "\n  ".join(bad)


# the NumPy reference kernels are lambdified from the SymPy model by design (tests only)
@pytest.mark.parametrize("module", sorted(m for m in MODULES if _room(m) in RUNTIME_ROOMS
                                          and m != "codegen.simulate.reference"))
def test_runtime_rooms_need_no_symbolic_tools(module):
    used = {t.split(".")[0] for t, _ in _imports(module, MODULES[module])}
    assert not used & SYMBOLIC, f"{module} imports {sorted(used & SYMBOLIC)} on a run-time path"


def test_no_import_cycles():
    graph = {m: _module_level_internal(m, p) for m, p in MODULES.items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for t in sorted(graph.get(m, ())):
            # a package importing its own submodules is how packages work
            if t == m or (m != "codegen" and t.startswith(m + ".")):
                continue
            if state.get(t) == 1:
                cyc = stack[stack.index(t):] + [t]
                raise AssertionError("import cycle: " + " -> ".join(cyc))
            if state.get(t) is None:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if state.get(m) is None:
            visit(m)


def test_checker_sees_an_upward_arrow(tmp_path):
    """The rule can fail: a simulate module importing the analysis room is caught."""
    fake = tmp_path / "fake.py"
    fake.write_text("from ..analysis.hopf import hopf_points\n")
    targets = [t for t, _ in _imports("codegen.simulate.fake", fake)]
    assert "codegen.analysis.hopf" in targets
    assert RANKS[_room("codegen.analysis.hopf")] > RANKS[_room("codegen.simulate.fake")]


def test_c_core_never_includes_python():
    glue = {"dde_pymodule.c"} | {p.name for p in CSRC.glob("dde_py_*.[ch]")}
    assert {"dde_py_common.c", "dde_py_integrate.c", "dde_py_stability.c", "dde_py_mms.c"} <= glue
    for path in sorted(CSRC.glob("*.[ch]")):
        if path.name in glue:
            continue
        assert "Python.h" not in path.read_text(), f"{path.name} includes Python.h (only the glue may)"
