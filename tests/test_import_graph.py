"""The project's imports point one way: envs/ (the task and its simulators) at the bottom, then perception/, then
run_utils.py (the scripts' shared plumbing), then the two scripts, with results/ (studies, tools, benchmarks) above
them all; and nowhere in a circle. Every import counts, also those inside functions, since a lazy import is an
arrow all the same. Built from the source with ast, so nothing is imported here."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# lower layers first: a module may import its own layer and the layers before it
LAYERS = ("envs", "perception", "run_utils", "scripts", "results")


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def layer_of(module: str) -> str:
    top = module.split(".")[0]
    return "scripts" if top.startswith("ppo_") else top


def project_modules() -> dict[str, Path]:
    paths = [*ROOT.glob("envs/**/*.py"), *ROOT.glob("perception/**/*.py"), *ROOT.glob("results/**/*.py")]
    paths += [ROOT / "run_utils.py", *ROOT.glob("ppo_*.py")]
    return {module_name(p): p for p in paths}


def imports_of(path: Path, modules: dict) -> set[str]:
    """The project modules `path` imports, anywhere in it; `from pkg import mod` counts as importing pkg.mod."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
        else:
            continue
        found.update(name for name in names if name in modules)
    return found - {module_name(path)}


def import_graph() -> dict[str, set[str]]:
    modules = project_modules()
    return {name: imports_of(path, modules) for name, path in modules.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle as a list of modules (its first module repeated at the end), or None."""
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = "done"
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_find_cycle_on_hand_made_graphs():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"b2", "c"}, "b2": set(), "c": {"b"}}) == ["b", "c", "b"]


def test_no_import_circles():
    assert find_cycle(import_graph()) is None


def test_no_import_points_up_a_layer():
    graph = import_graph()
    rank = {layer: i for i, layer in enumerate(LAYERS)}
    upward = sorted(
        f"{a} -> {b}" for a, targets in graph.items() for b in targets if rank[layer_of(b)] > rank[layer_of(a)]
    )
    assert upward == []


def test_the_graph_sees_the_imports_it_checks():
    """A graph that found nothing would pass the checks above: the scripts' known arrows are in it."""
    graph = import_graph()
    assert "run_utils" in graph["ppo_baseline"] and "envs.thor" in graph["run_utils"]  # lazy, in make_envs
    assert "perception.yolo_sam" in graph["ppo_perception"]
    assert "envs.minithor" in graph["envs.thor"]  # a lazy import (inside start_controller) counts
