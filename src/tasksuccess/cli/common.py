"""What the commands share: one-line option errors, the number types of their flags, the reader flags of every
format and the reading of the demos they name, and the flags and loading of a model for inference."""

from __future__ import annotations

import argparse

from tasksuccess.core.option_fields import MAX_SEED


class Parser(argparse.ArgumentParser):
    """Option errors as one line, like every other error, with where to read the options."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def whole_number(minimum: int, maximum: int | None = None):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum or (maximum is not None and value > maximum):
            bounds = f"from {minimum} to {maximum}" if maximum is not None else f"at least {minimum}"
            raise argparse.ArgumentTypeError(f"must be {bounds}, got {value}")
        return value

    return parse


POSITIVE = whole_number(1)
SEED = whole_number(0, MAX_SEED)


def threads(text: str) -> int | str:
    return text if text == "auto" else POSITIVE(text)


def read_demos_at(args: argparse.Namespace, path: str, image_size: int | None = None, like=None):
    """Demos at `path` in the format the user named (or the one detected), with its reader options.

    They decode one at a time when used (at `image_size` when given), so a data set
    larger than memory can be shown, predicted and scored. With `like` (a model),
    options the user did not give are those the model was trained with.
    """
    from tasksuccess.demos import read_demos

    return read_demos(path, format=args.format, lazy=True, image_size=image_size,
                      **reader_options_given(args, path, like))


def reader_options_given(args: argparse.Namespace, path: str | None = None, like=None) -> dict:
    from tasksuccess.demos.formats import options_like, reader_options

    given = {option.name: getattr(args, option.name) for option in reader_options()}
    if like is None:
        return given
    return options_like(like.training.data.reading, path, args.format, **given)


def add_format_options(parser: argparse.ArgumentParser) -> None:
    """--format, and a flag per reader option of the registered formats (demos/formats.py), with each one's help."""
    from tasksuccess.demos import format_names
    from tasksuccess.demos.formats import reader_options

    parser.add_argument("--format", default="auto", choices=["auto", *format_names()],
                        help="data format of the demos (default: auto, detected from what is on disk)")
    for option in reader_options():
        parser.add_argument("--" + option.name.replace("_", "-"), type=option.type, help=option.help)


def add_writer_option(parser: argparse.ArgumentParser) -> None:
    from tasksuccess.demos.formats import demo_format, writer_names

    parser.add_argument("--format", default="kitchen", choices=writer_names(),
                        help="; ".join(f"{name}: {demo_format(name).description}" for name in writer_names())
                        + " (default: kitchen)")


def add_inference_options(parser: argparse.ArgumentParser) -> None:
    from tasksuccess.inference import AUTO, backend_names

    parser.add_argument("--backend", choices=(AUTO, *backend_names()), default=AUTO,
                        help="what runs the networks: auto (OpenVINO where installed for frame models, else PyTorch), "
                             "PyTorch, torch.compile'd copies, ONNX Runtime or OpenVINO")
    from tasksuccess.classifier import PRECISIONS

    parser.add_argument("--precision", choices=PRECISIONS,
                        help="inference precision (default: the model's own, saved at training)")
    parser.add_argument("--threads", type=threads,
                        help="cores inference computes on: auto (the cores other processes leave free, read when "
                             "the model loads; every core on a quiet machine) or a number; default: auto (relabel: "
                             "the cores divided among its workers)")


def load_for_inference(args: argparse.Namespace):
    """The model of `model_dir`, run by the backend, precision and threads of add_inference_options' flags."""
    from tasksuccess.classifier import load

    return load(args.model_dir, backend=args.backend, precision=args.precision,
                **({"threads": args.threads} if args.threads else {}))
