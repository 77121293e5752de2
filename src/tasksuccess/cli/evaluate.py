"""`tasksuccess evaluate`: metrics, plots and timings of a saved model on labelled demos, and overlay videos."""

from __future__ import annotations

import argparse
from pathlib import Path

from tasksuccess.cli.common import (POSITIVE, add_format_options, add_inference_options, load_for_inference,
                                    read_demos_at)
from tasksuccess.core.errors import ConfigError
from tasksuccess.core.safe_outputs import check_folder


def evaluate(args: argparse.Namespace) -> None:
    from tasksuccess.evaluation import evaluate as run_evaluation

    if args.overlay:
        if args.report and Path(args.overlay).absolute() == Path(args.report).absolute():
            raise ConfigError(f"{args.overlay}: --report and --overlay need two different folders")
        check_folder(args.overlay, "overlays", args.overwrite, option="--overlay")
    classifier = load_for_inference(args)
    demos = read_demos_at(args, args.data, classifier.preprocessing.image_size, like=classifier)
    report = run_evaluation(classifier, demos, batch_size=args.batch_size, report_dir=args.report,
                            progress=not args.no_progress, overwrite=args.overwrite)
    print(report.table())
    if args.report:
        print(f"\nreport written to {args.report}")
    if args.overlay:
        from tasksuccess.label.overlay import write_overlay_videos

        stored = read_demos_at(args, args.data, like=classifier)  # the frames as stored, not at the model's size
        write_overlay_videos(args.overlay, stored, report, overwrite=args.overwrite, progress=not args.no_progress)
        print(f"overlay videos of {len(report.demo_names)} demos written to {args.overlay}")


def add_command(commands) -> None:
    evaluate_parser = commands.add_parser("evaluate", help="metrics, plots and timings on labelled demos")
    evaluate_parser.add_argument("model_dir")
    evaluate_parser.add_argument("data", help="folder of labelled test demos")
    evaluate_parser.add_argument("--report", help="folder for metrics.json and plots")
    evaluate_parser.add_argument("--overlay", metavar="DIR", help="folder for one overlay video per demo (<demo>.mp4): "
                                 "the frames with P(success), threshold, decision and label drawn on them")
    evaluate_parser.add_argument("--overwrite", action="store_true",
                                 help="replace a report or overlay videos written in --report or --overlay before")
    evaluate_parser.add_argument("--batch-size", type=POSITIVE, default=64, help="inference batch size (default: 64)")
    evaluate_parser.add_argument("--no-progress", action="store_true")
    add_inference_options(evaluate_parser)
    add_format_options(evaluate_parser)
    evaluate_parser.set_defaults(handler=evaluate)
