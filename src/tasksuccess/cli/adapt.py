"""`tasksuccess adapt`: a saved model fitted to a new scene from unlabelled demos (BatchNorm statistics,
threshold)."""

from __future__ import annotations

import argparse

from tasksuccess.cli.common import add_format_options, read_demos_at
from tasksuccess.core.safe_outputs import check_folder
from tasksuccess.decision import threshold_rule_names


def adapt(args: argparse.Namespace) -> None:
    from tasksuccess.classifier import load
    from tasksuccess.training.adapt import adapt_to_target

    out = check_folder(args.out, "model", args.overwrite)
    classifier = load(args.model_dir)
    target = read_demos_at(args, args.target, classifier.preprocessing.image_size, like=classifier)
    adapted = adapt_to_target(classifier, target, batch_norm=not args.keep_batch_norm, threshold_rule=args.threshold_rule)
    adapted.save(out, overwrite=args.overwrite)
    chosen = adapted.training.threshold
    rule = chosen.rule if chosen is not None else "the mean of its models' own"  # an ensemble's
    print(f"adapted {args.model_dir} to {len(target)} unlabelled demos of {args.target}: threshold "
          f"{adapted.threshold:.3f} ({rule}), BatchNorm statistics from "
          f"{'the model' if args.keep_batch_norm else 'the target frames'}; saved to {out}")


def add_command(commands) -> None:
    adapt_parser = commands.add_parser(
        "adapt", help="fit a saved model to a new scene from unlabelled demos (BatchNorm statistics, threshold)")
    adapt_parser.add_argument("model_dir")
    adapt_parser.add_argument("target", help="folder of demos of the new scene (labels unused)")
    adapt_parser.add_argument("--out", required=True, help="folder for the adapted model; must not exist or be empty")
    adapt_parser.add_argument("--overwrite", action="store_true", help="replace a model saved in --out before")
    adapt_parser.add_argument("--threshold-rule", default="auto", help="rule for the new threshold: auto (the default), "
                              f"{', '.join(threshold_rule_names())} or a number in (0, 1)")
    adapt_parser.add_argument("--keep-batch-norm", action="store_true",
                              help="keep the model's BatchNorm statistics (only the threshold changes)")
    add_format_options(adapt_parser)
    adapt_parser.set_defaults(handler=adapt)
