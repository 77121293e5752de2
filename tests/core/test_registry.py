"""The one registry type: register (a call or a decorator), look up with one error naming the known names, list in
an explicit order."""

import pytest

from tasksuccess.core.errors import ConfigError
from tasksuccess.core.registry import Registry


def test_a_registered_entry_is_found_by_name_and_returned_by_register():
    shapes = Registry[object]("reward")
    first = object()
    assert shapes.register("first", first) is first
    assert shapes.get("first") is first
    assert "first" in shapes and "second" not in shapes and len(shapes) == 1


def test_the_decorator_form_registers_and_returns_what_it_decorates():
    decoders = Registry("decoder")

    @decoders.register("frame")
    def frame():
        return "frame"

    assert decoders.get("frame") is frame and frame() == "frame"


def test_an_unknown_name_is_a_config_error_naming_the_kind_the_name_and_the_known_names():
    decoders = Registry("decoder")
    decoders.register("frame", 1)
    decoders.register("filter", 2)
    with pytest.raises(ConfigError, match=r"^unknown decoder 'x'; known: frame, filter$"):
        decoders.get("x")
    with pytest.raises(ConfigError, match="unknown decoder"):
        decoders.get(["frame"])  # unhashable, as a name from a JSON file may be
    assert ["frame"] not in decoders
    with pytest.raises(ConfigError, match="^unknown model 'x'; known: none registered$"):
        Registry("model").get("x")


def test_a_second_registration_is_the_same_error_type_and_keeps_the_first():
    formats = Registry("data format")
    formats.register("kitchen", "first")
    with pytest.raises(ConfigError, match="^data format 'kitchen' is registered twice$"):
        formats.register("kitchen", "second")
    with pytest.raises(ConfigError, match="registered twice"):
        formats.register("kitchen")("second")
    assert formats.get("kitchen") == "first" and formats.names() == ["kitchen"]


def test_reserved_names_cannot_be_registered_and_are_listed_first_among_the_known():
    backends = Registry("backend", reserved=("auto",))
    backends.register("torch", 1)
    with pytest.raises(ConfigError, match="backend 'auto' is registered twice"):
        backends.register("auto", 2)
    with pytest.raises(ConfigError, match="^unknown backend 'auto'; known: auto, torch$"):
        backends.get("auto")  # the caller answers "auto" before it looks a name up
    assert backends.names() == ["torch"] and "auto" not in backends


def test_names_are_in_registration_order_without_priorities():
    rules = Registry("threshold rule")
    for name in ("f1", "balanced", "prior"):
        rules.register(name, name.upper())
    assert rules.names() == list(rules) == ["f1", "balanced", "prior"]
    assert rules.items() == [("f1", "F1"), ("balanced", "BALANCED"), ("prior", "PRIOR")]


def test_priorities_order_names_lower_first_whatever_the_registration_order():
    formats = Registry("data format")
    formats.register("kitchen", "any folder", priority=100)
    formats.register("video", "videos", priority=40)
    formats.register("no-priority", "last")
    formats.register("lerobot", "meta/info.json", priority=10)
    formats.register("mime", "also videos", priority=30)
    formats.register("also-40", "after video", priority=40)
    formats.register("negative", "first", priority=-1.5)
    assert formats.names() == ["negative", "lerobot", "mime", "video", "also-40", "kitchen", "no-priority"]
    assert [entry for _, entry in formats.items()][:2] == ["first", "meta/info.json"]
    assert formats.priority("video") == 40 and formats.priority("no-priority") is None


@pytest.mark.parametrize("bad", ["", None, 3])
def test_a_name_must_be_a_non_empty_string(bad):
    with pytest.raises(ConfigError, match="non-empty name"):
        Registry("model").register(bad, object())


@pytest.mark.parametrize("bad", ["first", True, [1]])
def test_a_priority_must_be_a_number(bad):
    with pytest.raises(ConfigError, match="priority must be a number"):
        Registry("data format").register("x", object(), priority=bad)


def test_the_registry_type_knows_nothing_but_the_errors():
    """It sits in the core layer under every extension point, so it may import no other module of the package."""
    import ast
    from pathlib import Path

    import tasksuccess.core.registry

    tree = ast.parse(Path(tasksuccess.core.registry.__file__).read_text(encoding="utf-8"))
    imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    imported |= {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
    assert {name for name in imported if name.startswith("tasksuccess")} == {"tasksuccess.core.errors"}
