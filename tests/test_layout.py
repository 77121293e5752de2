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
