"""Imports run one way. Every module's imports (module level and inside functions) are parsed with ``ast`` and
checked against the layer graph below; so are import cycles and I/O in the pure law.

The layers are folders (a module may import from its own layer and from the layers above it in this list, never
below; ``control/*.py`` is the files directly in ``control/``, a file named alone is placed apart from its folder)::

    0  trajectories/                leaf: numpy/scipy/pinocchio only (frames, UR10e model, limits, sweeps, fourier,
                                    preflight, numerics: filters, derivatives, gap filling, coast segmentation,
                                    flange motion, the online estimator's slope)
    1  configs/, control/*.py,      shared foundations: the YAML files, the mock-up's wrench model, config loading,
       control/config/              logs, error types and exit codes, the helper processes' plumbing
       control/robot/interface.py,  the robot interface (Robot, RobotState, codes), the real-time priority of a
       control/robot/priority.py,   paced loop, the law's error type: foundations kept in their family's folder
       control/law/errors.py
    2  control/law/                 the admittance law and the push-phase pipeline: no I/O, no robot layer at all
    3  ident/                       identification: regressor, design, fits, sweep execution, config writing
    4  control/robot/               backends: the registry, ur_rtde, the simulator, the fake UR controller
    5  control/runner.py,           the real-time loop, its status line and summary, and the online identification
       control/run_stats.py,        beside it
       control/online/
    6  control/analysis/,           validation, push-phase fidelity, figures, report; the browser view (live and
       control/view/                replay), which draws what the analysis finds
    7  ident/cli/, control/cli/     the two command lines

``ident`` sits below ``control/robot/`` because ``ident.sweep`` drives any :class:`~control.robot.interface.Robot`
it is given (the CLI picks the backend).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("trajectories", "ident", "control", "configs")

# (rank, places): a folder ``x/`` holds every module below it, ``x/*.py`` the files directly in it, ``x/y.py`` one
# module; the most specific place wins (a file over ``x/*.py`` over the longest folder).
LAYERS: tuple[tuple[int, tuple[str, ...]], ...] = (
    (0, ("trajectories/",)),
    (1, ("configs/", "control/*.py", "control/config/",
         "control/robot/interface.py", "control/robot/priority.py", "control/law/errors.py")),
    (2, ("control/law/",)),
    (3, ("ident/",)),
    (4, ("control/robot/",)),
    (5, ("control/runner.py", "control/run_stats.py", "control/online/")),
    (6, ("control/analysis/", "control/view/")),
    (7, ("ident/cli/", "control/cli/")),
)

# Calls and imports that are I/O, not allowed in control.law (the law is pure math, driven by the runner).
IO_MODULES = ("os", "io", "sys", "socket", "selectors", "csv", "json", "yaml", "pathlib", "shutil", "tempfile",
              "subprocess", "threading", "signal", "logging", "matplotlib", "rtde_control", "rtde_receive", "time")
IO_CALLS = ("open", "print", "input")


@dataclass(frozen=True)
class Import:
    importer: str
    imported: str
    line: int


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def project_modules() -> dict[str, Path]:
    out: dict[str, Path] = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            out[module_name(path)] = path
    return out


MODULES = project_modules()


def _resolve(importer: str, is_package: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = importer.split(".") if is_package else importer.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _project_target(name: str) -> str | None:
    """The project module an import names (``from a.b import c`` may name module ``a.b.c`` or a name in ``a.b``)."""
    while name:
        if name in MODULES:
            return name
        name = name.rpartition(".")[0]
    return None


def imports_of(name: str) -> list[Import]:
    path = MODULES[name]
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    is_package = path.name == "__init__.py"
    out: list[Import] = []
    for node in ast.walk(tree):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(name, is_package, node)
            targets = [f"{base}.{a.name}" for a in node.names] if base else []
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "import_module" \
                and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str):
            targets = [node.args[0].value]
        for t in targets:
            mod = _project_target(t)
            if mod is not None and mod != name:
                out.append(Import(name, mod, node.lineno))
    return out


def _specificity(place: str, path: str) -> int:
    """How specifically ``place`` holds the file ``path`` (relative to the root): -1 when it does not hold it."""
    if place.endswith("/*.py"):
        folder = place[: -len("*.py")]
        return 2 * len(folder) if path.startswith(folder) and "/" not in path[len(folder):] else -1
    if place.endswith("/"):
        return 2 * len(place) - 1 if path.startswith(place) else -1
    return 10_000 if path == place else -1


def rank(module: str) -> int:
    path = MODULES[module].relative_to(ROOT).as_posix()
    best, best_score = -1, -1
    for r, places in LAYERS:
        for place in places:
            score = _specificity(place, path)
            if score > best_score:
                best, best_score = r, score
    assert best >= 0, f"{module} is in no layer: add its folder to LAYERS in {Path(__file__).name}"
    return best


ALL_IMPORTS = [imp for m in sorted(MODULES) for imp in imports_of(m)]


def test_every_module_has_a_layer() -> None:
    assert {"trajectories.frames", "ident.regressor", "control.runner", "control.law"} <= set(MODULES)
    for m in MODULES:
        rank(m)


def test_no_import_runs_against_the_layers() -> None:
    wrong = sorted({f"{MODULES[i.importer].relative_to(ROOT)}:{i.line}: {i.importer} (layer {rank(i.importer)}) "
                    f"imports {i.imported} (layer {rank(i.imported)})"
                    for i in ALL_IMPORTS if rank(i.imported) > rank(i.importer)})
    assert not wrong, "imports against the direction:\n" + "\n".join(wrong)


def test_trajectories_is_a_leaf() -> None:
    for name, path in MODULES.items():
        if not name.startswith("trajectories"):
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else []
            for n in names:
                top = n.split(".")[0]
                assert top in ("__future__", "trajectories", "numpy", "scipy", "pinocchio", "math", "abc",
                               "dataclasses", "typing", "functools", "collections"), f"{name}:{node.lineno} imports {n}"


def test_the_law_does_not_import_the_robot_layer() -> None:
    """Stricter than the layers: not even the robot interface (the law has its own error type; the runner maps it)."""
    wrong = sorted({f"{i.importer}:{i.line} imports {i.imported}" for i in ALL_IMPORTS
                    if i.importer.startswith("control.law") and i.imported.startswith("control.robot")})
    assert not wrong, "the law imports the robot layer:\n" + "\n".join(wrong)


def io_findings(name: str, tree: ast.AST) -> list[str]:
    """I/O in a module: imports of I/O modules, calls of ``open``/``print``/``input``, file and sleep methods."""
    found: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [f"{name}:{node.lineno} imports {a.name}" for a in node.names if a.name.split(".")[0] in IO_MODULES]
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            if node.module.split(".")[0] in IO_MODULES:
                found.append(f"{name}:{node.lineno} imports from {node.module}")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in IO_CALLS:
            found.append(f"{name}:{node.lineno} calls {node.func.id}()")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and \
                node.func.attr in ("write_text", "write_bytes", "mkdir", "unlink", "sleep", "savefig", "sendall"):
            found.append(f"{name}:{node.lineno} calls .{node.func.attr}()")
    return found


def test_the_law_does_no_io() -> None:
    found: list[str] = []
    for name, path in MODULES.items():
        if name == "control.law" or name.startswith("control.law."):
            found += io_findings(name, ast.parse(path.read_text(encoding="utf-8")))
    assert not found, "I/O in the pure law:\n" + "\n".join(found)


@pytest.mark.parametrize("source", ["import time", "from pathlib import Path", "print(1)", "open('f')",
                                    "time.sleep(0.1)", "Path('x').write_text('y')", "import yaml", "import socket"])
def test_io_is_recognised(source: str) -> None:
    assert io_findings("snippet", ast.parse("def f():\n    " + source + "\n"))


def test_pure_math_is_not_io() -> None:
    assert not io_findings("snippet", ast.parse("import math\nimport numpy as np\nx = np.cross(a, b) * math.pi\n"))


def _cycles() -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan), package ``__init__`` edges included."""
    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for i in ALL_IMPORTS:
        graph[i.importer].add(i.imported)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles() -> None:
    cycles = _cycles()
    assert not cycles, "import cycles (including function-level imports):\n" + "\n".join(" <-> ".join(c) for c in cycles)


@pytest.mark.parametrize("source, expected", [
    ("from control.payload import InertialParams", "control.payload"),
    ("from ..logs import LogData", "control.logs"),
    ("import trajectories.frames as frames", "trajectories.frames"),
])
def test_the_parser_sees_function_level_and_relative_imports(source: str, expected: str) -> None:
    """The checks above would pass vacuously if the parser missed imports: known imports inside a function are found."""
    tree = ast.parse("def f():\n    " + source + "\n")
    node = next(n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom)))
    if isinstance(node, ast.Import):
        target = node.names[0].name
    else:
        target = f"{_resolve('control.law.admittance', False, node)}.{node.names[0].name}"
    assert _project_target(target) == expected


@pytest.mark.parametrize("importer, imported", [
    ("trajectories.preflight", "control.config"),
    ("trajectories.preflight", "ident.regressor"),
    ("ident.sweep", "ident.cli"),
    ("ident.fit", "control.runner"),
    ("control.law", "control.robot"),
    ("control.runner", "control.cli"),
])
def test_the_layers_refuse_the_arrows_the_issue_names(importer: str, imported: str) -> None:
    assert rank(imported) > rank(importer)
