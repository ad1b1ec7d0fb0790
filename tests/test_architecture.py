"""The shape of the code base: no import cycles, the library apart from the stages, no world
named in the core, one episode loop, modules of a readable size."""

from __future__ import annotations

import ast
import re
from pathlib import Path

PKG = Path(__file__).resolve().parent.parent / "afford"


def _module(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


MODULES = {_module(p): p for p in PKG.rglob("*.py")}


def _top_level_imports(path: Path) -> set[str]:
    """afford modules imported at module level (not inside functions or TYPE_CHECKING)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: set[str] = set()

    def visit(nodes: list[ast.stmt]) -> None:
        for node in nodes:
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                continue
            if isinstance(node, ast.Import):
                out.update(a.name for a in node.names if a.name.startswith("afford"))
            elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("afford"):
                out.add(node.module)
                out.update(f"{node.module}.{a.name}" for a in node.names
                           if f"{node.module}.{a.name}" in MODULES)
            elif isinstance(node, ast.If | ast.Try):
                visit(node.body)
                visit(getattr(node, "orelse", []))

    visit(tree.body)
    return {m for m in out if m in MODULES}


def _all_imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


def test_no_import_cycles() -> None:
    graph = {m: _top_level_imports(p) - {m} for m, p in MODULES.items()}
    # a package imports its own submodules; that is not a cycle of modules
    for m in graph:
        graph[m] = {d for d in graph[m] if not d.startswith(m + ".")}
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(d):] + [d]))
            if d not in state:
                dfs(d)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            dfs(m)


def _library_files() -> list[Path]:
    return ([*(PKG / "conditions").rglob("*.py"), *(PKG / "policy").rglob("*.py"),
             PKG / "episode.py", PKG / "tasks.py", PKG / "worlds" / "base.py"])


def test_core_names_no_world() -> None:
    for p in _library_files():
        bad = {m for m in _all_imports(p) if m.startswith("afford.worlds.foraging")}
        assert not bad, f"{p.relative_to(PKG)} imports {bad}"
        text = p.read_text(encoding="utf-8")
        assert "pymunk" not in text, p


def test_library_has_no_file_io_or_console() -> None:
    for p in [*(PKG / "conditions").rglob("*.py"), *(PKG / "policy").rglob("*.py")]:
        imports = _all_imports(p)
        for banned in ("afford.io", "afford.logs", "rich", "matplotlib", "yaml", "pathlib"):
            assert not any(m == banned or m.startswith(banned + ".") for m in imports), \
                f"{p.relative_to(PKG)} imports {banned}"
        code = p.read_text(encoding="utf-8")
        assert not re.search(r"\b(open|print)\(", code), f"{p.relative_to(PKG)} does I/O"


def test_one_episode_loop() -> None:
    """Only the engine resets a world and runs skills in a loop."""
    for m, p in MODULES.items():
        if m in ("afford.episode",) or m.startswith("afford.worlds"):
            continue
        code = p.read_text(encoding="utf-8")
        assert ".run_skill(" not in code and "run_action(" not in code, \
            f"{m} runs skills itself; use afford.episode"
        assert not re.search(r"\.reset\(\s*(rng|episode_rng)", code), f"{m} resets a world itself"


def test_module_sizes() -> None:
    for m, p in MODULES.items():
        text = p.read_text(encoding="utf-8")
        n = text.count("\n")
        if n > 420:
            doc = ast.get_docstring(ast.parse(text)) or ""
            assert "Size:" in doc, f"{m} has {n} lines and no 'Size:' reason in its docstring"


# -- import direction (issue 23): stages -> library -> worlds' interface, never back ------------
#: Modules below the worlds: shared types, errors, bounds, config validation, seeding, statistics,
#: strict JSON (imports nothing of afford; the world checker's round trip uses it).
FOUNDATION = ("afford.types", "afford.errors", "afford.constants", "afford.config",
              "afford.seeds", "afford.stats", "afford.resources", "afford.logs.strictjson")
#: The worlds' interface and the worlds behind it; a world declares its feature language with
#: afford.conditions.features, so that module belongs here too.
WORLDS = ("afford.worlds", "afford.conditions.features")
#: The library: learning (conditions, policy), the episode engine, tasks, evaluation, metrics.
LIBRARY = ("afford.conditions", "afford.policy", "afford.episode", "afford.tasks",
           "afford.evaluate", "afford.metrics", "afford.stategraph")


def _layer(module: str) -> int:
    """0 foundation, 1 worlds, 2 library, 3 stages (everything else: commands, I/O, reports)."""
    for rank, prefixes in ((0, FOUNDATION), (1, WORLDS), (2, LIBRARY)):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return rank
    return 3


def _afford_imports(path: Path) -> set[str]:
    """Every afford module ``path`` imports anywhere (lazy imports and TYPE_CHECKING too)."""
    out = set()
    for m in _all_imports(path):
        while m and m not in MODULES:
            m = m.rpartition(".")[0]
        if m.startswith("afford") and m != "afford":
            out.add(m)
    return out


def test_imports_point_down_the_layers() -> None:
    """A module imports only from its own layer or below, even lazily: the library never reaches
    into a stage (run folders, logs, reports), a world never into the library."""
    names = ("foundation", "worlds", "library", "stages")
    bad = []
    for m, p in sorted(MODULES.items()):
        for d in sorted(_afford_imports(p)):
            if _layer(d) > _layer(m):
                bad.append(f"{m} ({names[_layer(m)]}) imports {d} ({names[_layer(d)]})")
    assert not bad, "\n".join(bad)


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of ``graph`` (module -> modules it imports), or None."""
    done: set[str] = set()

    def dfs(m: str, path: list[str]) -> list[str] | None:
        for d in sorted(graph[m]):
            if d in path:
                return path[path.index(d):] + [d]
            if d not in done and (found := dfs(d, [*path, d])):
                return found
        done.add(m)
        return None

    for m in sorted(graph):
        if found := dfs(m, [m]):
            return found
    return None


def test_no_import_cycles_inside_the_learning_packages() -> None:
    """conditions/ and policy/ have no cycle even through lazy or type-only imports (the GA and
    its estimator once met through a lazy module ``__getattr__``)."""
    for pkg in ("afford.conditions", "afford.policy"):
        mods = {m: p for m, p in MODULES.items() if m.startswith(pkg + ".")}
        graph = {m: {d for d in _afford_imports(p) if d in mods and d != m}
                 for m, p in mods.items()}
        found = _cycle(graph)
        assert found is None, "cycle: " + " -> ".join(found or [])


def test_bounds_are_defined_once() -> None:
    """The shared bounds live in afford/constants.py only (they were in three modules and a
    literal in a fourth): no other module assigns one of its names or spells 2**63 - 1."""
    import afford.constants as c

    names = {n for n in vars(c) if n.isupper()}
    for m, p in MODULES.items():
        if m == "afford.constants":
            continue
        text = p.read_text(encoding="utf-8")
        assert "2**63 - 1" not in text, f"{m} spells the largest seed itself"
        for node in ast.parse(text).body:
            targets = node.targets if isinstance(node, ast.Assign) else \
                [node.target] if isinstance(node, ast.AnnAssign) else []
            for t in targets:
                assert not (isinstance(t, ast.Name) and t.id in names), f"{m} defines {t.id}"


def test_generic_code_names_no_world_or_task() -> None:
    """The summary, the report and the rule learner name no world or task: targets, expected
    splits and references are experiment-config data, a world's name comes from its kind."""
    generic = [PKG / "summary.py", PKG / "report.py", *(PKG / "conditions").rglob("*.py")]
    for p in generic:
        tree = ast.parse(p.read_text(encoding="utf-8"))
        docs = {id(n.value) for n in ast.walk(tree) if isinstance(n, ast.Expr)}  # docstrings
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                    and id(node) not in docs:
                v = node.value
                assert v not in ("forage", "foraging", "minigrid") and "size(" not in v, \
                    f"{p.relative_to(PKG)} names {v!r}"
