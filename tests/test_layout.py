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
