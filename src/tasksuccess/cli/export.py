"""`tasksuccess export`: a trained model written as an ONNX file."""

from __future__ import annotations

import argparse


def export(args: argparse.Namespace) -> None:
    from tasksuccess.classifier import load

    classifier = load(args.model_dir)
    path = classifier.export_onnx(args.out, overwrite=args.overwrite)
    size = classifier.preprocessing.image_size
    print(f"wrote {path}: {classifier.display_name}, {len(classifier.networks)} network(s); input 'images' float32 "
          f"B x 3 x {size} x {size} in [0, 1] (resized bilinear with antialiasing), outputs 'member_logits' and "
          f"'success_probability'; threshold {classifier.threshold:.3f}")


def add_command(commands) -> None:
    export_parser = commands.add_parser("export", help="write a trained model as an ONNX file")
    export_parser.add_argument("model_dir")
    export_parser.add_argument("--format", choices=("onnx",), default="onnx")
    export_parser.add_argument("--out", required=True, help="the .onnx file to write")
    export_parser.add_argument("--overwrite", action="store_true", help="replace an ONNX file export wrote before")
    export_parser.set_defaults(handler=export)
