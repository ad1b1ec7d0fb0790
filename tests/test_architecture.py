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
