"""No import cycle inside ``insectdyn``, lazy (function-level) imports included.

Every module's imports are read with ``ast`` (all ``import`` statements anywhere in the file,
also inside functions and ``TYPE_CHECKING`` blocks), resolved to modules of the package, and the
graph is checked for cycles by depth-first search; a cycle is reported as its module chain.
A package's ``__init__`` importing its own submodules is not a cycle (Python initialises the
package first), so the implicit edge from a submodule to its parent package is not drawn.
"""

import ast
from pathlib import Path

import insectdyn

ROOT = Path(insectdyn.__file__).parent


def _module_name(path: Path) -> str:
    parts = ["insectdyn", *path.relative_to(ROOT).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in ROOT.rglob("*.py")}


def _targets(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The package modules that ``name`` imports."""
    is_package = path.name == "__init__.py"
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative import
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            for a in node.names:  # `from pkg import submodule` imports the submodule
                sub = f"{mod}.{a.name}"
                out.add(sub if sub in modules else mod)
    return {t for t in out if t in modules and t != name}


def import_graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _targets(name, path, modules) for name, path in modules.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle as [a, b, ..., a], or None."""
    state: dict[str, int] = {}  # 1: on the stack, 2: done
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_the_checker_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_the_graph_sees_lazy_imports():
    graph = import_graph()
    # insectdyn/__init__.py imports insectdyn.flight inside __getattr__ only
    assert "insectdyn.flight" in graph["insectdyn"]


def test_no_import_cycle_in_insectdyn():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


# flight/ by role, lowest first (docs/architecture.md): each imports only modules before it
FLIGHT_LAYERS = ("modes", "floquet_math", "differences", "results", "simulate", "averaging",
                 "solvers", "symbolic", "symbolic6", "casadi_trim", "trim_numeric", "lateral",
                 "control", "floquet6", "trim", "sensitivity", "calibrate", "stability", "cli")


def test_flight_modules_import_downward_only():
    graph = import_graph()
    flight = sorted(m for m in graph if m.startswith("insectdyn.flight."))
    assert flight == sorted(f"insectdyn.flight.{m}" for m in FLIGHT_LAYERS)  # the list is whole
    for k, name in enumerate(FLIGHT_LAYERS):
        deps = {d.removeprefix("insectdyn.flight.") for d in graph[f"insectdyn.flight.{name}"]
                if d.startswith("insectdyn.flight.")}
        assert deps <= set(FLIGHT_LAYERS[:k]), (name, deps - set(FLIGHT_LAYERS[:k]))
    # the aerodynamic interface knows no concrete model
    assert not {d for d in graph["insectdyn.aero.base"] if d != "insectdyn.aero.frame"
                and d.startswith("insectdyn.aero")}


def test_the_aerodynamic_interface_knows_no_concrete_model():
    graph = import_graph()
    assert {d for d in graph["insectdyn.aero.base"] if d.startswith("insectdyn.aero")} == \
        {"insectdyn.aero.frame"}
    assert not any(d.startswith("insectdyn.flight") for m, deps in graph.items()
                   if m.startswith("insectdyn.aero") for d in deps)
