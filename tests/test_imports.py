"""The package's own imports: no import circle between its modules, counting the imports inside
functions too, and an import inside a function only where it defers something heavy, saying so.

Read from the source with `ast`, nothing imported. An import names the module it loads: `from
synthglass.formats import native` is an edge to synthglass.formats.native, `from synthglass.scene
import build_scene` one to synthglass.scene (the package's __init__). A package's __init__ that its
submodules run first is not counted (every submodule would otherwise close a circle with its
package); `scene.builders`, which imports every module of synthglass/scene by name
(`discover_families`), is counted as importing each of them.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "synthglass"


def module_files(package: Path = PACKAGE) -> dict[str, Path]:
    """{dotted module name: file} of every module under `package` (a package by its __init__)."""
    modules = {}
    for path in sorted(package.rglob("*.py")):
        parts = path.relative_to(package.parent).with_suffix("").parts
        modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return modules


def _resolve(name: str, modules: dict[str, Path]) -> str | None:
    """The module of `modules` that importing `name` loads last (its longest prefix there)."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def imports_of(module: str, path: Path, modules: dict[str, Path]) -> list[tuple[str, int, bool]]:
    """(imported module of `modules`, line, inside a function) for every import in `path`."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            nested = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            names = []
            if isinstance(child, ast.Import):
                names = [alias.name for alias in child.names]
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:  # relative: from the package, one level up per extra dot
                    anchor = package.split(".")[:len(package.split(".")) - child.level + 1]
                    base = ".".join(anchor + ([base] if base else []))
                # `from a import b` loads the module a.b when there is one, else a.
                names = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                         for alias in child.names]
            for name in names:
                target = _resolve(name, modules)
                if target is not None and target != module:
                    found.append((target, child.lineno, in_function))
            visit(child, nested)

    visit(ast.parse(path.read_text(), str(path)), False)
    return found


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """{module: the modules it imports}, top-level and function-level imports alike."""
    graph = {module: {target for target, _, _ in imports_of(module, path, modules)}
             for module, path in modules.items()}
    registry = "synthglass.scene.builders"
    if registry in graph:  # discover_families imports every module of its package
        scene = registry.rpartition(".")[0]
        graph[registry] |= {m for m in modules if m.rpartition(".")[0] == scene and m != registry}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of `graph` as [a, b, ..., a], or None."""
    done: set[str] = set()
    path: list[str] = []
    on_path: set[str] = set()

    def visit(module: str) -> list[str] | None:
        path.append(module)
        on_path.add(module)
        for target in sorted(graph.get(module, ())):
            if target in on_path:
                return path[path.index(target):] + [target]
            if target not in done:
                cycle = visit(target)
                if cycle:
                    return cycle
        path.pop()
        on_path.discard(module)
        done.add(module)
        return None

    for module in sorted(graph):
        if module not in done:
            cycle = visit(module)
            if cycle:
                return cycle
    return None


def undocumented_deferrals(modules: dict[str, Path], package: Path = PACKAGE) -> list[str]:
    """`file:line` of each function-level import of a package module without a comment saying
    "deferred" on its line or the line above."""
    missing = []
    for module, path in modules.items():
        lines = path.read_text().splitlines()
        for _, line, in_function in imports_of(module, path, modules):
            if not in_function:
                continue
            own = lines[line - 1]
            above = lines[line - 2] if line >= 2 else ""
            said = any("#" in text and "deferred" in text.split("#", 1)[1] for text in (own, above))
            if not said:
                missing.append(f"{path.relative_to(package.parent)}:{line}: {own.strip()}")
    return missing


def test_the_package_has_no_import_circle():
    modules = module_files()
    assert "synthglass.scene.builders" in modules and len(modules) > 50
    cycle = find_cycle(import_graph(modules))
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_every_import_inside_a_function_says_what_it_defers():
    missing = undocumented_deferrals(module_files())
    assert not missing, ("imports inside functions without a '# deferred: ...' comment (lift them to "
                         "the top of the module unless they defer something heavy):\n" + "\n".join(missing))


def test_the_checks_find_a_circle_and_an_unsaid_deferral(tmp_path):
    package = tmp_path / "synthglass"
    (package / "scene").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "scene" / "__init__.py").write_text("")
    (package / "scene" / "types.py").write_text("from synthglass import geometry\n")
    (package / "geometry.py").write_text(
        "import numpy\n\n\ndef hit():\n    from synthglass.scene.raycast import cast\n")
    (package / "scene" / "raycast.py").write_text(
        "from .types import Rect\n\n\ndef cast():\n    # deferred: loads nothing, a test\n"
        "    from synthglass.scene import types\n")
    modules = module_files(package)
    graph = import_graph(modules)
    assert graph["synthglass.scene.raycast"] == {"synthglass.scene.types"}
    assert find_cycle(graph) == ["synthglass.geometry", "synthglass.scene.raycast", "synthglass.scene.types",
                                 "synthglass.geometry"]
    missing = undocumented_deferrals(modules, package)
    assert len(missing) == 1 and missing[0].startswith("synthglass/geometry.py:5:")
