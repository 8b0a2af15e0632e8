"""The house rules of the package, read from its source (ast), so that they cannot rot: the
layers and which may import which, no import circles (function-local imports included), and
validation without Warp. docs/architecture.md draws the same rules."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "warpdfc"

#: Each part of the package (a subpackage or a top-level module) and the parts it may import.
#: Read top-down: cli -> study -> run -> engine -> physics; validation -> config, scenes,
#: walls, physics; scenes and the engine never import each other, the run or a study; scenes and
#: walls read the config's schema machinery for their own keys, and the config never imports them.
ALLOWED = {
    "errors": set(),
    "result": set(),
    "physics": {"errors"},
    "toolpath": {"errors"},  # pure NumPy geometry; the print scene follows it
    "walls": {"errors", "physics", "config"},  # a wall type's config keys are its own (config.schema)
    "engine": {"errors", "physics", "walls"},
    "scenes": {"errors", "result", "physics", "walls", "config", "toolpath"},  # a scene's config keys are its own
    "config": {"errors", "physics"},
    "validation": {"errors", "config", "scenes", "walls", "physics"},
    "run": {"errors", "result", "physics", "walls", "engine", "scenes"},
    # a study asks the scene classes for their metrics (convergence metric, summary order)
    "study": {"errors", "result", "config", "validation", "run", "physics", "scenes"},
    "export": {"errors", "config", "validation", "scenes", "walls", "study", "physics"},
    "draw": {"errors", "study", "export"},  # pictures of a case file, read as the export reads it
    "cli": {"errors", "validation", "study", "export", "draw"},
    "__init__": {"run", "validation", "study", "result", "errors"},  # the public face, lazily
    "__main__": {"cli"},
}
#: Modules that import Warp: only these layers may (validation, config and scenes never do).
WARP_LAYERS = {"physics", "walls", "engine", "run", "study"}


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def part_of(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return "__init__"
    return parts[1]


def imports_of(path: Path) -> list[tuple[str, int, bool]]:
    """(imported warpdfc module, line, at module level) for every import in `path`, the
    function-local ones too. ``from warpdfc.x import y`` counts as importing ``warpdfc.x.y``
    when that is a module, else ``warpdfc.x``."""
    return imports_of_source(path.read_text(), module_name(path), is_package=path.name == "__init__.py")


def imports_of_source(source: str, this: str, *, is_package: bool = False) -> list[tuple[str, int, bool]]:
    tree = ast.parse(source)
    package = this if is_package else this.rpartition(".")[0]
    top_level = {id(node) for node in tree.body}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno, id(node) in top_level) for a in node.names if a.name.startswith("warpdfc")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if not mod.startswith("warpdfc"):
                continue
            for a in node.names:
                sub = f"{mod}.{a.name}"
                is_module = (PACKAGE.parent / Path(*sub.split("."))).with_suffix(".py").exists() or \
                    (PACKAGE.parent / Path(*sub.split(".")) / "__init__.py").exists()
                out.append((sub if is_module else mod, node.lineno, id(node) in top_level))
    return out


def graph() -> dict[str, list[tuple[str, int, bool]]]:
    return {module_name(p): imports_of(p) for p in sorted(PACKAGE.rglob("*.py"))}


def test_every_part_of_the_package_has_a_layer():
    parts = {part_of(m) for m in graph()}
    assert parts <= set(ALLOWED), f"parts without a rule in ALLOWED: {sorted(parts - set(ALLOWED))}"


def forbidden_arrows(imports: dict) -> list[str]:
    bad = []
    for module, imported in imports.items():
        here = part_of(module)
        for target, line, _ in imported:
            there = part_of(target) if target != "warpdfc" else "__init__"
            if there != here and there not in ALLOWED[here]:
                bad.append(f"{module}:{line} imports {target} ({here} -> {there} is not allowed)")
    return bad


def circles(imports: dict) -> list[list[str]]:
    edges = {m: {t for t, _, _ in imp if t != m} for m, imp in imports.items()}
    # importing warpdfc.a.b also runs warpdfc.a: an edge to the package too
    for m in edges:
        for t in list(edges[m]):
            parts = t.split(".")
            edges[m] |= {".".join(parts[:k]) for k in range(2, len(parts)) if ".".join(parts[:k]) in edges}
        edges[m].discard(m)
    state, stack, found = {}, [], []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in sorted(edges.get(m, ())):
            if t not in edges:
                continue
            if state.get(t) == 1:
                found.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m)
    return found


def test_no_forbidden_arrow():
    bad = forbidden_arrows(graph())
    assert not bad, "\n".join(bad)


def test_no_import_circle():
    found = circles(graph())
    assert not found, "import circles:\n" + "\n".join(" -> ".join(c) for c in found)


def test_the_rules_find_what_they_forbid(tmp_path):
    """A rule that cannot fail is no rule: a function-local import of the engine by validation
    and a circle between two modules are both found."""
    probe = tmp_path / "probe.py"
    probe.write_text("def f():\n    from warpdfc.engine import solver\n")
    local = imports_of_source(probe.read_text(), "warpdfc.validation.probe")
    assert local == [("warpdfc.engine.solver", 2, False)]
    assert forbidden_arrows({"warpdfc.validation.probe": local})
    loop = {"warpdfc.run.a": [("warpdfc.run.b", 1, True)], "warpdfc.run.b": [("warpdfc.run.a", 1, False)]}
    assert circles(loop) == [["warpdfc.run.a", "warpdfc.run.b", "warpdfc.run.a"]]


def test_warp_only_where_allowed():
    bad = []
    for path in sorted(PACKAGE.rglob("*.py")):
        part = part_of(module_name(path))
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            if any(n == "warp" or n.startswith("warp.") for n in names) and part not in WARP_LAYERS:
                bad.append(f"{module_name(path)}:{node.lineno} imports Warp")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("code", [
    "import warpdfc; warpdfc.load_config('configs/quickstart.yaml')",
    "from warpdfc import cli; cli.main(['validate', 'configs/print-window.yaml'])",
])
def test_validating_a_config_does_not_import_warp(code):
    root = PACKAGE.parent
    check = f"import sys; {code}; assert 'warp' not in sys.modules, 'warp was imported'"
    p = subprocess.run([sys.executable, "-c", check], cwd=root, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
