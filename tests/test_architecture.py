"""The package's architecture: no import circle, and the folders are its layers.

Every import counts, those inside functions included (an import moved into a
function hides a circle, it does not remove one); only imports under
``if TYPE_CHECKING:`` are left out, since they never run.
"""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx
import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "colony_abm"


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py")}


def _type_checking_lines(tree: ast.Module) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.body:
                lines.update(range(child.lineno, (child.end_lineno or child.lineno) + 1))
    return lines


def _resolve(importer: str, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    is_package = MODULES[importer].name == "__init__.py"
    base = importer.split(".")[: len(importer.split(".")) - node.level + (1 if is_package else 0)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(name: str) -> set[str]:
    """The colony_abm modules that module ``name`` imports (a name imported from a package that
    is itself a module counts as that module)."""
    tree = ast.parse(MODULES[name].read_text())
    skip = _type_checking_lines(tree)
    found: set[str] = set()
    for node in ast.walk(tree):
        if getattr(node, "lineno", None) in skip:
            continue
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            source = _resolve(name, node)
            for alias in node.names:  # a submodule by name, else a name the package itself defines
                sub = f"{source}.{alias.name}"
                found.add(sub if sub in MODULES else source)
    return {m for m in found if m in MODULES and m != name}


def import_graph() -> nx.DiGraph:
    graph = nx.DiGraph()
    for name in MODULES:
        graph.add_node(name)
        graph.add_edges_from((name, target) for target in imports_of(name))
    return graph


def test_no_module_imports_itself_through_others():
    cycles = list(nx.simple_cycles(import_graph()))
    assert cycles == [], "import circles: " + "; ".join(" -> ".join([*c, c[0]]) for c in cycles[:5])


def test_the_graph_sees_imports_inside_functions():
    # run() imports the figures only when it writes them: that import must still count
    assert "colony_abm.runs.figures" in imports_of("colony_abm.runs.simulation")


LAYERS = [  # a package may import its own layer and those below it, never one above
    {"colony_abm.errors", "colony_abm.runtime", "colony_abm.fields"},
    {"colony_abm.mechanisms"},  # the decision rules, their parameters validated by fields
    {"colony_abm.config"},  # a scenario: its mechanism looked up in the registry
    {"colony_abm.core.world"},  # the simulation of a scenario, in rooms: switching, energy, draws
    {"colony_abm.core.motion"},  # how robots move
    {"colony_abm.core.information", "colony_abm.core.tasks"},  # what robots know; several tasks
    {"colony_abm.core.clock"},  # the timeline and the kernel that advances it
    {"colony_abm.core.agents"},  # the agents engine
    {"colony_abm.core"},  # the Mesa model and its robots, over the rooms
    {"colony_abm.theory"},
    {"colony_abm.runs"},
    {"colony_abm.stats"},
    {"colony_abm.batch", "colony_abm.viz", "colony_abm.report", "colony_abm.tune", "colony_abm.fit"},
    {"colony_abm.commands"},
]


def _layer(module: str) -> int:
    for depth, packages in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in packages):
            return depth
    raise AssertionError(f"{module} belongs to no layer: add its package to LAYERS")


@pytest.mark.parametrize("name", sorted(m for m in MODULES if m != "colony_abm"))
def test_a_module_imports_nothing_from_a_layer_above_its_own(name):
    above = sorted(t for t in imports_of(name) if t != "colony_abm" and _layer(t) > _layer(name))
    assert above == [], f"{name} (layer {_layer(name)}) imports {above}"


def test_the_layers_order_what_used_to_cross():
    # the scenario looks its mechanism up (config above mechanisms), the simulation runs a scenario
    # (core above config), and the statistics need nothing of batch (stats below it)
    order = ["colony_abm.fields", "colony_abm.mechanisms.registry", "colony_abm.config.schema", "colony_abm.core.model"]
    assert [_layer(m) for m in order] == sorted({_layer(m) for m in order})
    assert _layer("colony_abm.stats.sensitivity") < _layer("colony_abm.batch.sampling")


CORE = PACKAGE / "core"
ROOMS = sorted(p.parent.name for p in CORE.glob("*/__init__.py"))


def test_core_is_in_rooms_each_with_a_one_line_purpose():
    assert ROOMS == ["agents", "clock", "information", "motion", "tasks", "world"]
    for room in ROOMS:
        doc = ast.get_docstring(ast.parse((CORE / room / "__init__.py").read_text()))
        assert doc and "\n" not in doc.strip(), f"core/{room} needs a one-line purpose"


def test_the_core_shell_holds_only_the_model_its_robots_and_their_records():
    shell = sorted(p.stem for p in CORE.glob("*.py") if p.stem != "__init__")
    assert shell == ["datacollection", "model", "recording", "robots", "warm"]
