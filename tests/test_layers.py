"""The import graph follows the layers of docs/architecture.md: no import of a layer above, no module-level cycle.

The graph is built from the sources with ``ast`` (nothing is imported), module-level and function-level imports
apart: a function-level import runs only when called, so it may break a cycle, but it is still a dependency, and an
upward one is allowed only where ALLOWED_UPWARD says why.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "src" / "omniadapt"
ARCHITECTURE = ROOT / "docs" / "architecture.md"

# (importer, imported): the function-level upward imports the architecture keeps, each with its reason.
ALLOWED_UPWARD = {
    # SimResult.plot is the README's API (res.plot("errors")); it delegates to the presentation layer at call time.
    ("omniadapt.simulation.result", "omniadapt.plots"),
}


# Names the root __init__ defines before anything else and that any module may read: the root imports nothing at
# run time (its names load on first use, PEP 562; test_the_root_imports_nothing_at_run_time checks it).
ROOT_CONSTANTS = {"__version__"}


def module_name(path: Path, package: Path) -> str:
    parts = list(path.relative_to(package.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path, package: Path, modules: set[str]) -> list[tuple[str, bool]]:
    """(imported module, at module level?) for every import of the package in ``path``. ``from X import a`` names the
    submodule X.a when there is one, else X (a package: its ``__init__``)."""
    name = module_name(path, package)
    here = name if path.name == "__init__.py" else name.rpartition(".")[0]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    top = {id(node) for node in tree.body}
    for node in tree.body:  # an import under a module-level if/try still runs at import time
        if isinstance(node, (ast.If, ast.Try)):
            top |= {id(n) for n in ast.walk(node) if isinstance(n, (ast.Import, ast.ImportFrom))}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")[:len(here.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            targets = [f"{source}.{a.name}" if f"{source}.{a.name}" in modules else source for a in node.names
                       if not (source == package.name and a.name in ROOT_CONSTANTS)]
        else:
            continue
        found += [(t, id(node) in top) for t in targets if t in modules]
    return found


def import_graph(package: Path) -> dict[str, list[tuple[str, bool]]]:
    """Every module of ``package`` -> its imports of the package, (module, at module level?)."""
    files = {module_name(p, package): p for p in package.rglob("*.py")}
    return {m: imports(p, package, set(files)) for m, p in files.items()}


def layers(text: str) -> list[list[str]]:
    """The layers of the architecture's diagram, top first: each line of the first code block under "## Layers" that
    starts in the first column lists its modules ("cli/" a package, "plots.py" or "fast/layout.py" a module) before
    two spaces; a module's own line places it apart from its package's."""
    block = text.split("## Layers", 1)[1].split("```", 2)[1].split("\n", 1)[1]  # after the fence's info string
    found = []
    for line in block.splitlines():
        if line and not line[0].isspace():
            names = re.split(r"\s{2,}", line.strip())[0]
            found.append([n.strip().removesuffix("/").removesuffix(".py").replace("/", ".") for n in names.split(",")])
    return found


def layer_of(text: str):
    """A function: module name -> its layer's index (0 the top), or None for a module the diagram does not place."""
    index = {}
    for i, names in enumerate(layers(text)):
        for n in names:
            index["omniadapt" if n == "__init__" else f"omniadapt.{n}"] = i

    def find(module: str):
        parts = module.split(".")
        for k in range(len(parts), 1 if len(parts) > 1 else 0, -1):  # the root's line places only the root
            if ".".join(parts[:k]) in index:
                return index[".".join(parts[:k])]
        return None

    return find


def violations(graph, find) -> tuple[list[str], list[str]]:
    """(modules no layer places, upward imports as "a -> b (module level | in a function)")."""
    unplaced = sorted(m for m in graph if find(m) is None)
    upward = sorted(f"{a} -> {b} ({'module level' if top else 'in a function'})"
                    for a, edges in graph.items() for b, top in edges
                    if find(a) is not None and find(b) is not None and find(b) < find(a)
                    and (top or (a, b) not in ALLOWED_UPWARD))
    return unplaced, upward


def module_level_cycle(graph) -> list[str] | None:
    """One cycle of module-level imports, or None. (A package's ``__init__`` that imports its submodules is no
    cycle: Python runs it first, and the submodules do not import it back unless an edge says so.)"""
    edges = {m: {b for b, top in e if top and b != m} for m, e in graph.items()}
    state, stack = {}, []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for b in sorted(edges.get(m, ())):
            if state.get(b) == "open":
                return stack[stack.index(b):] + [b]
            if b not in state and (cycle := visit(b)):
                return cycle
        state[m] = "done"
        stack.pop()
        return None

    for m in sorted(edges):
        if m not in state and (cycle := visit(m)):
            return cycle
    return None


def test_every_module_has_a_layer_and_no_import_points_up():
    unplaced, upward = violations(import_graph(PACKAGE), layer_of(ARCHITECTURE.read_text(encoding="utf-8")))
    assert not unplaced, f"modules docs/architecture.md's Layers section does not place: {unplaced}"
    assert not upward, "imports of a layer above (docs/architecture.md, Layers):\n" + "\n".join(upward)


def test_campaigns_ask_simulation_not_fast():
    """Which kernel serves a batch and how many runs fill it are simulation's answers (batch.serving_kernel,
    runs_to_fill): a campaign that read fast/'s lane counts or kernel kinds would break with every kernel change."""
    graph = import_graph(PACKAGE)
    into_fast = sorted(f"{a} -> {b}" for a, edges in graph.items() if a.startswith("omniadapt.campaign")
                       for b, _ in edges if b.startswith("omniadapt.fast"))
    assert not into_fast, into_fast


def test_the_root_imports_nothing_at_run_time():
    """What lets any module read ROOT_CONSTANTS: the root's module body imports nothing, but for static tools."""
    tree = ast.parse((PACKAGE / "__init__.py").read_text(encoding="utf-8"))
    run_time = [node for node in tree.body if isinstance(node, (ast.Import, ast.ImportFrom))
                and not (isinstance(node, ast.ImportFrom) and node.module == "__future__")]
    assert not run_time, [ast.unparse(node) for node in run_time]


def test_no_cycle_of_module_level_imports():
    graph = import_graph(PACKAGE)
    assert module_level_cycle(graph) is None, module_level_cycle(graph)


def write(root: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    return root / "omniadapt"


DOC = """## Layers

```
__init__.py           the package
cli/                  top
simulation/           middle
model/, registry.py   bottom
```
"""


@pytest.mark.parametrize(("source", "level", "edge"), [
    ("from ..cli import main\n", "module level", "omniadapt.model.robot -> omniadapt.cli.main"),
    ("def f():\n    from ..simulation import run\n", "in a function", "omniadapt.model.robot -> omniadapt.simulation"),
    ("import omniadapt.cli.main\n", "module level", "omniadapt.model.robot -> omniadapt.cli.main"),
    ("from .. import cli\n", "module level", "omniadapt.model.robot -> omniadapt.cli"),
])
def test_an_upward_import_is_found(tmp_path, source, level, edge):
    """The checker itself, on a small package: an upward import at module level or in a function fails, naming it;
    a downward one passes."""
    pkg = write(tmp_path, {"omniadapt/__init__.py": "", "omniadapt/cli/__init__.py": "", "omniadapt/cli/main.py": "",
                           "omniadapt/simulation/__init__.py": "from ..model import robot\n",
                           "omniadapt/model/__init__.py": "", "omniadapt/model/robot.py": source,
                           "omniadapt/registry.py": ""})
    unplaced, upward = violations(import_graph(pkg), layer_of(DOC))
    assert unplaced == [] and upward == [f"{edge} ({level})"]


def test_an_unplaced_module_and_a_cycle_are_found(tmp_path):
    pkg = write(tmp_path, {"omniadapt/__init__.py": "", "omniadapt/model/__init__.py": "from . import a\n",
                           "omniadapt/model/a.py": "from . import b\n", "omniadapt/model/b.py": "from .a import x\n",
                           "omniadapt/extra.py": "def f():\n    from .model import a\n",
                           "omniadapt/registry.py": "", "omniadapt/cli/__init__.py": "",
                           "omniadapt/simulation/__init__.py": ""})
    graph = import_graph(pkg)
    unplaced, _ = violations(graph, layer_of(DOC))
    assert unplaced == ["omniadapt.extra"]
    assert module_level_cycle(graph) in (["omniadapt.model.a", "omniadapt.model.b", "omniadapt.model.a"],
                                         ["omniadapt.model.b", "omniadapt.model.a", "omniadapt.model.b"])
    # a function-level import breaks a cycle: b importing a inside a function is not one
    write(tmp_path, {"omniadapt/model/b.py": "def f():\n    from .a import x\n"})
    assert module_level_cycle(import_graph(pkg)) is None
