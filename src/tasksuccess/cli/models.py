"""`tasksuccess models`: the registered models, what each reads and its options."""

from __future__ import annotations

import argparse
from dataclasses import fields

from tasksuccess.evaluation.text_tables import format_table


def list_models(args: argparse.Namespace) -> None:
    from tasksuccess.models.registry import model_names, model_spec

    rows = []
    for name in model_names():
        spec = model_spec(name)
        options = ", ".join(f"{item.name}={item.default}" for item in fields(spec.config))
        if spec.training_defaults:
            options += "; trains with " + ", ".join(f"{key}={value}" for key, value in spec.training_defaults.items())
        rows.append({"model": name, "reads": spec.reads, "target data": "yes" if spec.adapts_to_target else "no",
                     "options (defaults)": options, "what": spec.description})
    print(format_table(rows, ["model", "reads", "target data", "options (defaults)", "what"]))


def add_command(commands) -> None:
    models = commands.add_parser("models", help="list the models, what each reads and its options")
    models.set_defaults(handler=list_models)
