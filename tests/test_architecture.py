"""The package's structure: no import cycle anywhere in tether_env/ or agents/ (every
import counts, function-level ones too: a cycle broken by a late import is still a cycle), the
physics imports nothing above it, and the environment layer reads no model through reflection or
private attributes; agents/ in rooms by role, the package never reaching into studies/ (by an import
or an importlib look-up), and every importlib look-up naming a module that exists."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("tether_env", "agents")
#: modules that import nothing from the package, so every layer (the physics included) may use them
LEAVES = ("tether_env.constants", "tether_env.errors", "tether_env.resources")


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join(parts)] = path
    return mods


def _imports(name: str, path: Path, mods: dict) -> set[str]:
    """The project modules ``name`` imports (the most specific module of each import; a package's
    own ``__init__`` only when a name is taken from it)."""
    is_pkg = path.name == "__init__.py"
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name in mods:
                    out.add(a.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for a in node.names:
                sub = f"{target}.{a.name}"
                if sub in mods:
                    out.add(sub)
                elif target in mods:
                    out.add(target)
    out.discard(name)
    return out


def _graph():
    mods = _modules()
    return {m: _imports(m, p, mods) for m, p in mods.items()}


def test_no_import_cycle():
    graph = _graph()
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                cycle = stack[stack.index(n):] + [n]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_physics_imports_nothing_above_it():
    graph = _graph()
    for m, deps in graph.items():
        if m == "tether_env.physics" or m.startswith("tether_env.physics."):
            above = sorted(d for d in deps if not (d.startswith("tether_env.physics") or d in LEAVES))
            assert not above, f"{m} imports {above} (physics may import only itself and {LEAVES})"
    for leaf in LEAVES:
        assert not graph[leaf], f"{leaf} is a leaf module but imports {sorted(graph[leaf])}"


def test_tether_env_does_not_import_agents():
    for m, deps in _graph().items():
        if m.startswith("tether_env"):
            assert not [d for d in deps if d.startswith("agents")], m


def test_envs_read_models_through_their_contract():
    """No ``inspect``, no getattr over kernel names, no private attribute of another object."""
    for path in sorted((ROOT / "tether_env" / "envs").glob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
                assert "inspect" not in names, f"{path.name} imports inspect"
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("getattr", "hasattr"):
                obj = ast.unparse(node.args[0])
                name = ast.unparse(node.args[1]) if len(node.args) > 1 else ""
                assert "model" not in obj and "kernel" not in name and "lm" != obj and "db" != obj, \
                    f"{path.name}:{node.lineno}: {ast.unparse(node)}: a model's contract is declared, not discovered"
            if isinstance(node, ast.Attribute) and ast.unparse(node) == "sys.modules":
                pytest.fail(f"{path.name}:{node.lineno}: looks a model's module up in sys.modules")
            if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                    and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))):
                pytest.fail(f"{path.name}:{node.lineno}: reads the private attribute {node.attr!r} of another object")


ROOMS = ("policies", "training", "evaluation", "design")
#: the rooms a room may import from (besides itself, agents.common and tether_env): a policy never
#: imports how it is trained, evaluated or designed
ROOM_DEPENDS = {"policies": (), "training": ("policies",), "evaluation": ("policies",),
                "design": ("policies", "evaluation")}


def _string_lookups(path: Path) -> list[tuple[int, str]]:
    """The string constants of a module that uses ``importlib`` or ``__import__`` (each a possible
    dynamic look-up), with their lines."""
    tree = ast.parse(path.read_text(), str(path))
    uses = any(isinstance(n, (ast.Import, ast.ImportFrom)) and any(a.name == "importlib" for a in n.names)
               or isinstance(n, ast.Name) and n.id == "__import__" for n in ast.walk(tree))
    if not uses:
        return []
    return [(n.lineno, n.value) for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)]


def test_agents_live_in_rooms_by_role():
    mods = _modules()
    for room in ROOMS:
        assert f"agents.{room}" in mods, f"agents/{room}/ is missing"
    top = sorted(m for m in mods if m.count(".") == 1 and m.startswith("agents."))
    for m in top:  # the top level holds the commands (a build_parser and a main from a room) and common
        if m in ("agents.common", "agents.__main__") or m.split(".")[1] in ROOMS:
            continue
        src = mods[m].read_text()
        assert "def " not in src and "class " not in src, f"{m}: the top level holds command entry points only"
    graph = _graph()
    for m, deps in graph.items():
        parts = m.split(".")
        if parts[0] != "agents" or len(parts) < 2 or parts[1] not in ROOMS:
            continue
        for d in deps:
            dp = d.split(".")
            if dp[0] == "agents" and len(dp) > 1 and dp[1] in ROOMS and dp[1] != parts[1]:
                assert dp[1] in ROOM_DEPENDS[parts[1]], f"{m} imports {d}: agents.{parts[1]} may use only " \
                                                        f"{ROOM_DEPENDS[parts[1]] or 'itself'}"


def test_the_package_never_imports_a_study():
    study_names = {p.stem for p in (ROOT / "studies").rglob("*.py")}
    mods = _modules()
    for m, path in mods.items():
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            for n in names:
                assert n.split(".")[0] not in study_names | {"studies"}, f"{m}:{node.lineno} imports the study {n}"
        for line, text in _string_lookups(path):
            assert not text.startswith("studies") and text.split(".")[0] not in study_names, \
                f"{m}:{line}: looks up {text!r}, a study"


def test_every_importlib_lookup_names_an_existing_module():
    mods = _modules()
    for m, path in mods.items():
        for line, text in _string_lookups(path):
            target = text.split(":")[0]  # "module:attribute" names a module's attribute
            if target.split(".")[0] in PACKAGES and "." in target and " " not in target:
                assert target in mods, f"{m}:{line}: looks up {text!r}, which is no module of the package"
