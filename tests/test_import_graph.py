"""The import graph of `auv_hunt_env` and `baselines`, read statically from the sources (ast): no circles, and the
env never imports `baselines` (docs/design.md, "Layout").

Every `import` / `from ... import` counts, at module level or inside a function (a lazy import is still an
arrow), except under `if TYPE_CHECKING:`. `from P import name` is an arrow to the module `P.name` when there is
one, else to `P`; a module's implicit import of its parent packages is not an arrow (Python imports them first).
The policy registry's `"module:attr"` strings are not imports: they are resolved when `make` builds a policy.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("auv_hunt_env", "baselines")


def _modules() -> dict[str, tuple[Path, bool]]:
    """module name -> (file, is a package)."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            is_pkg = parts[-1] == "__init__"
            out[".".join(parts[:-1] if is_pkg else parts)] = (path, is_pkg)
    return out


def _type_checking(node: ast.AST) -> bool:
    test = node.test if isinstance(node, ast.If) else None
    return isinstance(test, ast.Name) and test.id == "TYPE_CHECKING" or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST):
    """The Import / ImportFrom nodes of `tree`, skipping `if TYPE_CHECKING:` blocks."""
    todo = [tree]
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        for child in ast.iter_child_nodes(node):
            if isinstance(node, ast.If) and _type_checking(node) and child in node.body:
                continue
            todo.append(child)


def _known(name: str, modules) -> str | None:
    """`name` or its longest prefix that is one of `modules`."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def import_graph() -> dict[str, set[str]]:
    """module -> the modules of PACKAGES it imports."""
    modules = _modules()
    graph: dict[str, set[str]] = {}
    for mod, (path, is_pkg) in modules.items():
        targets: set[str | None] = set()
        for node in _imports(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                targets |= {_known(a.name, modules) for a in node.names}
                continue
            if node.level:
                base = mod.split(".") if is_pkg else mod.split(".")[:-1]
                base = base[:len(base) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module
            for a in node.names:
                sub = f"{source}.{a.name}"
                targets.add(sub if sub in modules else _known(source, modules))
        graph[mod] = {t for t in targets if t is not None and t != mod}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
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


@pytest.fixture(scope="module")
def graph():
    return import_graph()


def test_the_graph_is_read(graph):
    """The reader sees what it should (relative, lazy and submodule imports), so an empty answer means something."""
    assert "baselines.bench.spec" in graph["baselines.bench.run"]  # from .spec import ...
    assert "baselines.bench.figures" in graph["baselines.bench.run"]  # from . import figures, inside a function
    assert "baselines.policies.rollout" in graph["baselines.bench.runner"]  # from ..policies.rollout import ...
    assert "auv_hunt_env.extras" in graph["baselines.learn.sb3"]  # absolute
    assert graph["baselines"] == {"baselines.policies.protocol", "baselines.policies.registry",
                                  "baselines.policies.rollout"}


def test_no_import_circles(graph):
    assert cycles(graph) == []


def test_cycles_are_found():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_env_never_imports_baselines(graph):
    up = {m: sorted(t for t in ts if t.partition(".")[0] == "baselines")
          for m, ts in graph.items() if m.partition(".")[0] == "auv_hunt_env"}
    assert {m: ts for m, ts in up.items() if ts} == {}
    for path in (ROOT / "auv_hunt_env").rglob("*.py"):  # nor by name (importlib.import_module, __import__, ...)
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", None)) in (
                    "import_module", "__import__", "find_spec", "require"):
                names = [a.value for a in node.args if isinstance(a, ast.Constant) and isinstance(a.value, str)]
                assert not any(n.partition(".")[0] == "baselines" for n in names), (path.name, names)


def _room(module: str) -> str:
    """`env` for auv_hunt_env, else the room of baselines (`policies`, `bench`, ...; `facade` for baselines)."""
    parts = module.split(".")
    return "env" if parts[0] == "auv_hunt_env" else parts[1] if len(parts) > 1 else "facade"


# the arrows between rooms that docs/design.md draws ("Layout"); `cli` reaches the others by name at run time
ROOMS = {
    "env": set(),
    "policies": {"env"},
    "facade": {"policies"},
    "identity": {"env"},
    "bench": {"env", "facade", "identity", "policies"},
    "perf": {"env", "facade", "bench"},
    "learn": {"env", "facade", "identity", "policies", "bench"},
    "cli": {"env", "identity"},
    "__main__": {"cli"},
}


def test_rooms_import_only_downwards(graph):
    arrows = {(_room(m), _room(t)) for m, ts in graph.items() for t in ts if _room(m) != _room(t)}
    assert {a for a in arrows if a[1] not in ROOMS.get(a[0], set())} == set()


def test_the_facade_and_the_registry_import_no_heavy_code(graph):
    """`import baselines` reaches the policy API only: no benchmark, learner or speed module (the registry's
    entries are `"module:attr"` strings)."""
    seen, todo = set(), ["baselines"]
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo += graph[m]
    ours = sorted(m for m in seen if m.startswith("baselines"))
    assert ours == ["baselines", "baselines.policies.protocol", "baselines.policies.registry",
                    "baselines.policies.rollout"]
