"""`tasksuccess predict`: P(success) and the decision per frame of one demo (and the progress of a model with a timing
path), as CSV, and an overlay video."""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from tasksuccess.cli.common import (POSITIVE, add_format_options, add_inference_options, load_for_inference,
                                    read_demos_at, reader_options_given)
from tasksuccess.core.errors import ConfigError
from tasksuccess.core.safe_outputs import check_file, output_file
from tasksuccess.decision import decoder_names

# time_s: the source's timestamp (variable-rate video); decision: the model's call at its threshold, not a label
PREDICTIONS_HEADER = "frame,time_s,p_success,decision"
EARLIER_PREDICTIONS_HEADERS = ("frame,time_s,p_success,label", "frame,p_success,label")  # what earlier versions wrote


def _is_predictions_csv(path: Path) -> bool:
    """Only a CSV that `predict` wrote may be replaced with --overwrite."""
    try:
        with open(path, encoding="utf-8") as file:
            return file.readline().startswith((PREDICTIONS_HEADER, *EARLIER_PREDICTIONS_HEADERS))
    except (OSError, UnicodeDecodeError):
        return False


def predict(args: argparse.Namespace) -> None:
    from tasksuccess.demos import read_demo

    if args.out:
        check_file(args.out, args.overwrite, made_here=_is_predictions_csv)
    if args.overlay:
        from tasksuccess.label.overlay import check_overlay_path, write_overlay_video

        if args.out and Path(args.overlay).absolute() == Path(args.out).absolute():
            raise ConfigError(f"{args.overlay}: --out and --overlay need two different files")
        check_overlay_path(args.overlay, args.overwrite)
    classifier = load_for_inference(args)
    decoder = args.decoder or classifier.decoder
    demo = _one_demo(args, read_demos_at(args, args.path, classifier.preprocessing.image_size, like=classifier))
    scored = classifier.predict_episode(demo, batch_size=args.batch_size, decoder=decoder)
    probabilities, threshold, members = scored.probability, classifier.threshold_for(decoder), len(classifier.networks)
    timed = scored.progress is not None  # a timing path: its progress from the same pass
    rows = [PREDICTIONS_HEADER.split(",") + (["uncertainty", "uncertain"] if members > 1 else [])
            + (["progress"] if timed else [])]
    rows += [[index, f"{time:.6f}", f"{probability:.6f}", int(probability >= threshold)]
             + ([f"{scored.spread[index]:.6f}", int(scored.uncertain[index])] if members > 1 else [])
             + ([f"{scored.progress[index]:.6f}"] if timed else [])
             for index, (time, probability) in enumerate(zip(demo.frame_times, probabilities))]
    if not args.out:
        csv.writer(sys.stdout).writerows(rows)
    else:
        with output_file(args.out, args.overwrite, made_here=_is_predictions_csv) as temporary:
            with open(temporary, "w", newline="", encoding="utf-8") as file:
                csv.writer(file).writerows(rows)
    if args.overlay:  # the frames as stored, not at the model's input size
        stored = read_demo(args.path, format=args.format, **reader_options_given(args, args.path, like=classifier))
        write_overlay_video(args.overlay, stored, probabilities, threshold, overwrite=args.overwrite)


def _one_demo(args: argparse.Namespace, demos):
    """The demo predict scores; a dataset of several is refused with the option (or path) that picks one."""
    from tasksuccess.demos.formats import demo_format

    if len(demos) == 1:
        return demos[0]
    names = [entry.name for entry in demos.entries]
    shown = ", ".join(names) if len(names) <= 3 else f"{names[0]}, {names[1]}, ..., {names[-1]}"
    reader = demo_format(demos.reading["format"])
    if "episodes" in reader.options(reader.read):
        raise ConfigError(f"{args.path}: holds {len(names)} episodes ({shown}) and predict scores one; choose it "
                          f"with --episodes INDEX (the number in its name)")
    raise ConfigError(f"{args.path}: holds {len(names)} demos ({shown}) and predict scores one; pass the path of one")


def add_command(commands) -> None:
    predict_parser = commands.add_parser("predict", help="P(success) per frame of a demo or a folder of frames, as CSV "
                                         "(and the progress, for a model with a timing path)")
    predict_parser.add_argument("model_dir")
    predict_parser.add_argument("path", help="a demo folder, a folder of frames or a video file")
    predict_parser.add_argument("--out", help="CSV file to write (default: standard output)")
    predict_parser.add_argument("--overlay", metavar="VIDEO", help="also write the demo as an MP4 with P(success), "
                                "threshold, decision and label drawn on each frame")
    predict_parser.add_argument("--overwrite", action="store_true",
                                help="replace a CSV or overlay video that predict wrote before")
    predict_parser.add_argument("--batch-size", type=POSITIVE, default=64)
    predict_parser.add_argument("--decoder", choices=decoder_names(), help="default: the model's own")
    add_inference_options(predict_parser)
    add_format_options(predict_parser)
    predict_parser.set_defaults(handler=predict)
