"""The house rules, checked on the source: no import cycles, imports only downward, every
package installed.

The graph is read from the source with :mod:`ast` — every ``import`` of a
``wheelchair_twin`` module anywhere in a file, also the ones inside functions (a lazy import
is still a dependency) — so the test needs nothing imported.
"""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import pytest
from paths import REPO

ROOTS = {"models": "models", "twin": "twin", "identification": "identification",
         "pipeline": "pipeline"}
PREFIX = "wheelchair_twin"

#: layers from the bottom; a module may import its own layer or one below it (and the
#: graph must have no cycle, which rules out two modules of one layer importing each other)
LAYERS = [
    ["models"],
    ["twin"],
    ["identification"],
    ["pipeline.kernels", "pipeline.geometry"],
    ["pipeline.perception"],
    ["pipeline.slam", "pipeline.planning", "pipeline.control", "pipeline.braking"],
    ["pipeline.evaluation.metrics", "pipeline.evaluation.passage", "pipeline.evaluation.comfort",
     "pipeline.evaluation.consistency", "pipeline.beliefs"],
    ["pipeline.loop", "pipeline.policy"],
    ["pipeline.warmup", "pipeline.evaluation"],
    ["pipeline.sweeps", "pipeline.view", "pipeline.env_common", "pipeline.gym_env",
     "pipeline.dm_control_env"],
    ["pipeline.bench"],
    ["pipeline.cli"],
]


def _modules() -> dict[str, Path]:
    out = {}
    for root, folder in ROOTS.items():
        for f in sorted((REPO / folder).rglob("*.py")):
            rel = f.relative_to(REPO / folder).with_suffix("")
            parts = [root, *rel.parts]
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


MODULES = _modules()


def _resolve(name: str) -> str | None:
    """A dotted ``wheelchair_twin`` import → our module name (without the prefix)."""
    if not name.startswith(PREFIX + "."):
        return None
    name = name[len(PREFIX) + 1:]
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            # `from pkg import mod` imports the submodule when there is one
            names = [f"{node.module}.{a.name}" for a in node.names] + [node.module]
        else:
            continue
        found |= {m for m in map(_resolve, names) if m}
    return found


GRAPH = {m: _imports(p) - {m} for m, p in MODULES.items()}


def _layer(module: str) -> int:
    best, rank = -1, None
    for i, layer in enumerate(LAYERS):
        for prefix in layer:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, rank = len(prefix), i
    if rank is None:
        raise AssertionError(f"{module} is in no layer of {__name__}.LAYERS")
    return rank


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _package_parents(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """Importing ``a.b.c`` runs ``a/__init__`` and ``a/b/__init__`` first: add those edges."""
    g = {m: set(d) for m, d in graph.items()}
    for m, deps in graph.items():
        for d in deps:
            parts = d.split(".")
            for k in range(1, len(parts)):
                parent = ".".join(parts[:k])
                if parent in MODULES and parent != m and not m.startswith(parent + "."):
                    g[m].add(parent)
    return g


def test_the_checker_finds_a_cycle_and_an_upward_import():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _layer("twin.sim") < _layer("pipeline.loop")
    assert _imports(REPO / "pipeline" / "warmup.py") >= {"pipeline.perception.features",
                                                         "pipeline.slam.ekf"}


def test_no_import_cycles():
    assert _cycles(_package_parents(GRAPH)) == []


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_only_go_downward(module):
    upward = sorted(d for d in GRAPH[module] if _layer(d) > _layer(module))
    assert not upward, f"{module} imports {upward} from a layer above it"


def test_the_kernel_decorator_imports_nothing_of_the_pipeline():
    assert GRAPH["pipeline.kernels"] == set()


#: the one exception to "only twin/ imports mujoco or dm_control": the dm_control
#: environment wraps the twin in dm_control's reinforcement-learning interface
#: (``dm_control.rl``, an abstract Physics and Task, no MuJoCo of its own) — an interface, as
#: gymnasium's is for gym_env; anything else of dm_control there (``dm_control.mujoco``,
#: ``mjcf``) would be physics outside twin/ and still fails
RL_INTERFACE = {"pipeline.dm_control_env": ("dm_control.rl",)}


def _physics_imports(module: str, path: Path) -> list[str]:
    """The mujoco / dm_control modules ``module`` imports beyond its allowance."""
    allowed = RL_INTERFACE.get(module, ())
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            # `from dm_control import mujoco` is dm_control.mujoco
            names = [f"{node.module}.{a.name}" for a in node.names]
        else:
            continue
        found += [n for n in names if n.split(".")[0] in ("mujoco", "dm_control")
                  and not any(n == a or n.startswith(a + ".") for a in allowed)]
    return found


def test_only_twin_imports_mujoco():
    for module, path in MODULES.items():
        if module.split(".")[0] == "twin":
            continue
        assert _physics_imports(module, path) == [], module


def test_the_dm_control_allowance_is_narrow(tmp_path):
    ok, bad = tmp_path / "ok.py", tmp_path / "bad.py"
    ok.write_text("from dm_control.rl import control\nimport dm_control.rl.control\n")
    bad.write_text("from dm_control import mujoco\nfrom dm_control.mjcf import Physics\n"
                   "import mujoco\n")
    assert _physics_imports("pipeline.dm_control_env", ok) == []
    assert _physics_imports("pipeline.dm_control_env", bad) == [
        "dm_control.mujoco", "dm_control.mjcf.Physics", "mujoco"]
    assert _physics_imports("pipeline.gym_env", ok) == ["dm_control.rl.control"] * 2


def test_every_package_is_installed():
    conf = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    listed = set(conf["tool"]["setuptools"]["packages"])
    packages = {f"{PREFIX}.{m}" for m, p in MODULES.items() if p.name == "__init__.py"}
    assert packages == listed
