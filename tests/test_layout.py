"""The house's layering rules, read from the source: data goes one way, and private names stay home."""

import ast
from pathlib import Path

import tasksuccess

SOURCE = Path(tasksuccess.__file__).parent


def imports(path: Path):
    """(module imported from, names) of every import in a source file."""
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module:
            yield node.module, [alias.name for alias in node.names]
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, []


def test_training_never_imports_evaluation():
    found = [(path.name, module) for path in (SOURCE / "training").glob("*.py") for module, _ in imports(path)
             if module.startswith("tasksuccess.evaluation")]
    assert not found


def test_no_module_imports_another_modules_private_name():
    found = [(str(path.relative_to(SOURCE)), module, name) for path in SOURCE.rglob("*.py")
             for module, names in imports(path) if module.startswith("tasksuccess")
             for name in names if name.startswith("_") and not name.startswith("__")]
    assert not found


def test_no_function_over_80_lines_and_no_class_over_250():
    """Long bodies hide what a function does; the limits are issue 24's."""
    found = []
    for path in SOURCE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            limit = (80 if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
                     else 250 if isinstance(node, ast.ClassDef) else None)
            if limit and node.end_lineno - node.lineno + 1 > limit:
                found.append((str(path.relative_to(SOURCE)), node.name, node.end_lineno - node.lineno + 1))
    assert not found


# ---- imports only downward (issue 39) ------------------------------------------------------------------
# The layers, bottom first (docs/architecture.md, "The layers"). A module belongs to the layer of its longest matching
# entry ("x.*" is the package x and everything under it, a plain name that module alone), and imports only from its
# own layer and the ones below; within a layer, no import cycle either.
LAYERS = [
    ("core", ["tasksuccess.core.*", "tasksuccess.demos.demo"]),
    ("data", ["tasksuccess.demos.*", "tasksuccess.sim.*"]),
    ("models", ["tasksuccess.models.*"]),
    ("decision", ["tasksuccess.decision.*"]),
    ("inference", ["tasksuccess.inference.*"]),
    ("export", ["tasksuccess.export.*"]),
    ("persistence", ["tasksuccess.persistence.*"]),
    ("scoring", ["tasksuccess.scoring.*"]),
    ("training", ["tasksuccess.training.*"]),
    ("evaluation", ["tasksuccess.evaluation.*"]),
    ("compute", ["tasksuccess.compute.*"]),
    ("rewards and labelling", ["tasksuccess.reward.*", "tasksuccess.label.*"]),
    ("experiments", ["tasksuccess.experiments.*"]),
    ("public API", ["tasksuccess", "tasksuccess.classifier", "tasksuccess.ensemble"]),
    ("command line", ["tasksuccess.cli.*", "tasksuccess.__main__"]),
]


def module_name(path: Path) -> str:
    parts = ("tasksuccess", *path.relative_to(SOURCE).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(path): path for path in sorted(SOURCE.rglob("*.py"))}


def dependencies(name: str) -> set[str]:
    """The package's modules that module `name` imports, anywhere in it: an import inside a function is still a
    dependency, and so is one under `if TYPE_CHECKING:` (a type names what a module depends on).
    `from package import module` is that module, `from module import name` the module."""
    path = MODULES[name]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # from . import x, from ..y import x
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parts, base] if base else parts)
            found.update(f"{base}.{alias.name}" if f"{base}.{alias.name}" in MODULES else base for alias in node.names)
    return {module for module in found if module in MODULES and module != name}


GRAPH = {name: dependencies(name) for name in MODULES}


def layer_of(name: str) -> int | None:
    """The index in LAYERS of the module's layer (None: in none)."""
    best = None
    for index, (_, patterns) in enumerate(LAYERS):
        for pattern in patterns:
            package = pattern.removesuffix(".*")
            if name == package or (pattern.endswith(".*") and name.startswith(package + ".")):
                if best is None or len(package) > best[0]:
                    best = (len(package), index)
    return None if best is None else best[1]


def import_cycles() -> list[list[str]]:
    """Cycles of modules that import each other, each as the list of its modules (the first again at the end): a
    depth-first walk of the import graph finds at least one through every knot there is."""
    cycles, finished = [], set()
    for start in sorted(GRAPH):
        path, on_path = [], set()

        def visit(name: str) -> None:
            path.append(name)
            on_path.add(name)
            for imported in sorted(GRAPH[name]):
                if imported in on_path:
                    cycles.append(path[path.index(imported):] + [imported])
                elif imported not in finished:
                    visit(imported)
            on_path.discard(path.pop())
            finished.add(name)

        if start not in finished:
            visit(start)
    return cycles


def test_the_import_graph_sees_imports_inside_functions_and_for_types():
    assert "tasksuccess.evaluation.plots" in GRAPH["tasksuccess.evaluation.evaluate"]  # inside a method
    assert "tasksuccess.evaluation.evaluate" in GRAPH["tasksuccess.label.overlay"]  # under if TYPE_CHECKING
    assert "tasksuccess.sim" in GRAPH["tasksuccess.cli.demos"]  # from tasksuccess import sim: the module


def test_no_import_cycle():
    cycles = [" -> ".join(cycle) for cycle in import_cycles()]
    assert not cycles, "modules that import each other:\n  " + "\n  ".join(cycles)


def test_every_module_is_in_a_declared_layer():
    outside = [name for name in MODULES if layer_of(name) is None]
    assert not outside, f"in no layer of LAYERS (add each where its imports put it): {', '.join(outside)}"


def test_no_module_imports_a_layer_above_its_own():
    upward = [f"{name} ({LAYERS[layer_of(name)][0]}) imports {imported} ({LAYERS[layer_of(imported)][0]})"
              for name in sorted(GRAPH) for imported in sorted(GRAPH[name])
              if None not in (layer_of(name), layer_of(imported)) and layer_of(imported) > layer_of(name)]
    assert not upward, "imports that go up a layer:\n  " + "\n  ".join(upward)
