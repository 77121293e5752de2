"""Bad input in image folders, demo.json, training options, saved models and output paths (the catalogue's first chapter)."""

from __future__ import annotations

import os
import shutil
import struct
import tempfile
import zlib
from pathlib import Path

import torch
from catalogue import Catalogue, demo_copy, fail_on, first_demo, first_frame, model_copy, predict_with, show
from catalogue import shared  # noqa: F401 (the fixture)
from helpers.demos import square_demo
from PIL import Image
from safetensors.torch import load_file, save_file

from tasksuccess.cli import main
from tasksuccess.demos import write_demos

TRAIN = ["--epochs", "1", "--image-size", "64", "--folds", "2", "--no-progress"]
catalogue = Catalogue()
case = catalogue.case

# ---- folders and images ------------------------------------------------------------------------


@case("no such folder")
def missing_folder(tmp, shared, monkeypatch):
    return show(tmp / "missing")


@case("not a folder")
def file_instead_of_folder(tmp, shared, monkeypatch):
    (tmp / "notes.txt").write_text("hello")
    return show(tmp / "notes.txt")


@case("no demos found")
def empty_folder(tmp, shared, monkeypatch):
    (tmp / "empty").mkdir()
    return show(tmp / "empty")


@case("hold no images")
def empty_label_folders(tmp, shared, monkeypatch):
    (tmp / "demo" / "Non-success").mkdir(parents=True)
    (tmp / "demo" / "Success").mkdir()
    return show(tmp / "demo")


@case("not a readable image")
def corrupt_png(tmp, shared, monkeypatch):
    data = demo_copy(tmp, shared)
    first_frame(data).write_bytes(b"\x89PNG\r\n\x1a\n this is not an image")
    return show(data)[0], first_frame(data)


@case("not a readable image")
def empty_png(tmp, shared, monkeypatch):
    data = demo_copy(tmp, shared)
    first_frame(data).write_bytes(b"")
    return show(data)[0], first_frame(data)


@case("not a readable image")
def truncated_png(tmp, shared, monkeypatch):
    data = demo_copy(tmp, shared)
    first_frame(data).write_bytes(first_frame(data).read_bytes()[:100])
    return show(data)[0], first_frame(data)


@case("not a readable image")
def corrupt_jpeg(tmp, shared, monkeypatch):
    data = demo_copy(tmp, shared)
    frame = first_frame(data)
    jpeg = frame.with_suffix(".jpg")
    Image.open(frame).save(jpeg)
    frame.unlink()
    jpeg.write_bytes(jpeg.read_bytes()[:20] + bytes(range(256)) * 4)
    return show(data)[0], jpeg


def huge_png(width: int, height: int, pixels: bool = True) -> bytes:
    """A one-bit black PNG of that size: a few kilobytes on disk, `width * height` pixels decoded."""

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    header = struct.pack(">IIBBBBB", width, height, 1, 0, 0, 0, 0)
    rows = zlib.compress(bytes(1 + (width + 7) // 8) * height, 9) if pixels else b""
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + (chunk(b"IDAT", rows) if pixels else b"") + chunk(b"IEND", b"")


@case("too large to be a camera frame")
def decompression_bomb(tmp, shared, monkeypatch):
    data = demo_copy(tmp, shared)
    first_frame(data).write_bytes(huge_png(40000, 40000, pixels=False))  # 1.6 gigapixels: past Pillow's error limit
    return show(data)[0], first_frame(data)


@case("too large to be a camera frame")
def image_past_pillows_warning_limit(tmp, shared, monkeypatch):
    data = demo_copy(tmp, shared)
    first_frame(data).write_bytes(huge_png(12000, 12000))  # 144 megapixels: Pillow only warns
    return show(data)[0], first_frame(data)


@case("which does not exist")
def dangling_link_among_the_frames(tmp, shared, monkeypatch):
    data = demo_copy(tmp, shared)
    link = first_frame(data)
    link.unlink()
    link.symlink_to(tmp / "gone.png")
    return show(data)[0], link


@case("all frames of a demo must have one size")
def frames_of_two_sizes(tmp, shared, monkeypatch):
    data = demo_copy(tmp, shared)
    Image.new("RGB", (32, 32)).save(first_frame(data))
    return show(data)[0], first_demo(data)


@case("cannot be read")
def unreadable_folder(tmp, shared, monkeypatch):
    data = demo_copy(tmp, shared)
    fail_on(monkeypatch, Path, "iterdir", first_demo(data) / "Success")
    return show(data)[0], first_demo(data) / "Success"


@case("cannot be read")
def unreadable_image(tmp, shared, monkeypatch):
    import PIL.Image

    data = demo_copy(tmp, shared)
    frame = first_frame(data)
    original = PIL.Image.open

    def guarded(path, *args, **kwargs):
        if Path(path) == frame:
            raise PermissionError(13, "Permission denied", str(path))
        return original(path, *args, **kwargs)

    monkeypatch.setattr(PIL.Image, "open", guarded)
    return show(data)[0], frame


@case("has both")
def two_success_folders(tmp, shared, monkeypatch):
    data = demo_copy(tmp, shared)
    shutil.copytree(first_demo(data) / "Success", first_demo(data) / "success")
    return show(data)[0], first_demo(data)


@case("has both")
def two_non_success_folders(tmp, shared, monkeypatch):
    data = demo_copy(tmp, shared)
    shutil.copytree(first_demo(data) / "Non-success", first_demo(data) / "non_success")
    return show(data)[0], first_demo(data)


@case("cannot be put in time order")
def differently_named_frames_without_numbers(tmp, shared, monkeypatch):
    data = demo_copy(tmp, shared)
    frame = first_frame(data)
    frame.rename(frame.with_name("start.png"))
    for path in (first_demo(data) / "Success").iterdir():
        path.rename(path.with_name("done_" + path.name))
    return show(data)[0], frame.with_name("start.png")


@case("holds splits, not demos")
def root_of_splits(tmp, shared, monkeypatch):
    shutil.copytree(shared.data, tmp / "all" / "Train")
    return show(tmp / "all")


# ---- demo.json ---------------------------------------------------------------------------------


def with_demo_json(tmp, shared, text: str | None = None, folder: bool = False):
    data = demo_copy(tmp, shared)
    path = first_demo(data) / "demo.json"
    path.unlink()
    if folder:
        path.mkdir()
    else:
        path.write_text(text)
    return show(data)[0], path


@case("not valid JSON")
def demo_json_not_json(tmp, shared, monkeypatch):
    return with_demo_json(tmp, shared, "{fps: 10")


@case("expected a JSON object")
def demo_json_a_list(tmp, shared, monkeypatch):
    return with_demo_json(tmp, shared, "[10]")


@case("is not a file")
def demo_json_a_folder(tmp, shared, monkeypatch):
    return with_demo_json(tmp, shared, folder=True)


@case("fps must be a positive finite number")
def demo_json_fps_text(tmp, shared, monkeypatch):
    return with_demo_json(tmp, shared, '{"fps": "abc"}')


@case("fps must be a positive finite number")
def demo_json_fps_inf_text(tmp, shared, monkeypatch):
    return with_demo_json(tmp, shared, '{"fps": "inf"}')


@case("fps must be a positive finite number")
def demo_json_fps_overflow(tmp, shared, monkeypatch):
    return with_demo_json(tmp, shared, '{"fps": 1e999}')


@case("fps must be a positive finite number up to 1000")
def demo_json_fps_absurd(tmp, shared, monkeypatch):
    return with_demo_json(tmp, shared, '{"fps": 1e308}')


@case("fps must be a positive finite number")
def demo_json_fps_zero(tmp, shared, monkeypatch):
    return with_demo_json(tmp, shared, '{"fps": 0}')


@case("fps must be a positive finite number")
def demo_json_fps_negative(tmp, shared, monkeypatch):
    return with_demo_json(tmp, shared, '{"fps": -5}')


@case("fps must be a positive finite number")
def demo_json_fps_boolean(tmp, shared, monkeypatch):
    return with_demo_json(tmp, shared, '{"fps": true}')


@case("cannot be read")
def demo_json_unreadable(tmp, shared, monkeypatch):
    argv, path = with_demo_json(tmp, shared, '{"fps": 10}')
    fail_on(monkeypatch, Path, "read_bytes", path)
    return argv, path


# ---- training data and options -----------------------------------------------------------------


def train_argv(data: Path, out: Path, *extra: str) -> list[str]:
    return ["train", str(data), "--model", "fcn", "--out", str(out), *TRAIN, *extra]


def train_option(tmp, shared, option: str, value: str):
    return train_argv(shared.data, tmp / "model", option, value), option.lstrip("-").replace("-", "_")


@case("has no success labels")
def train_on_unlabelled_frames(tmp, shared, monkeypatch):
    return train_argv(shared.frames, tmp / "model"), shared.frames


@case("a classifier needs both classes")
def train_on_one_class(tmp, shared, monkeypatch):
    write_demos([square_demo(index, frames=6, success_from=6) for index in range(2)], tmp / "data")
    return train_argv(tmp / "data", tmp / "model"), "training"


@case("leave none to validate on")
def train_on_two_frames(tmp, shared, monkeypatch):
    write_demos([square_demo(0, frames=2, success_from=1)], tmp / "data")
    return train_argv(tmp / "data", tmp / "model"), "2 training frames"


@case("holds no labelled episode")
def train_adding_rollouts_none_of_them_labelled(tmp, shared, monkeypatch):
    return train_argv(shared.data, tmp / "model", "--add", str(shared.frames)), shared.frames


@case("diverged")
def train_that_diverges(tmp, shared, monkeypatch):
    return train_option(tmp, shared, "--learning-rate", "1e9")[0], "lower the learning rate"


for option, value, expect in [
    ("--epochs", "0", "epochs=0"), ("--batch-size", "0", "batch_size=0"), ("--learning-rate", "-1", "learning_rate=-1"),
    ("--learning-rate", "inf", "learning_rate=inf"), ("--learning-rate", "nan", "learning_rate=nan"),
    ("--image-size", "5000", "image_size=5000"), ("--image-size", "32", "image_size=32"), ("--folds", "1", "folds=1"),
    ("--validation-fraction", "1.5", "validation_fraction=1.5"), ("--threshold-rule", "abc", "threshold_rule='abc'"),
    ("--threshold-rule", "2", "threshold_rule"), ("--patience", "0", "patience=0"), ("--ema-decay", "1", "ema_decay=1"),
    ("--ensemble", "0", "ensemble='0'"), ("--device", "tpu", "device='tpu'"), ("--rewind", "1.5", "rewind=1.5"),
]:
    def setup(tmp, shared, monkeypatch, option=option, value=value):
        return train_option(tmp, shared, option, value)

    setup.__name__ = f"train_{option[2:]}_{value}"
    case(expect)(setup)

for option, value in [("--seed", "-1"), ("--seed", str(2**40)), ("--epochs", "abc"), ("--augment", "bogus")]:
    def setup(tmp, shared, monkeypatch, option=option, value=value):
        return train_argv(shared.data, tmp / "model", option, value), option

    setup.__name__ = f"train_{option[2:]}_{value}"
    case("error: argument " + option, code=2)(setup)


@case("fcn reads single frames")
def train_a_frame_model_on_rewound_clips(tmp, shared, monkeypatch):
    return train_option(tmp, shared, "--rewind", "0.5")


@case("not a timm model name")
def train_on_an_unknown_backbone(tmp, shared, monkeypatch):
    return train_argv(shared.data, tmp / "model", "--model", "nasnet", "--backbone", "no-such-net"), "no-such-net"


@case("backbone weights file not found")
def train_with_a_missing_weights_file(tmp, shared, monkeypatch):
    missing = tmp / "resnet10t.pth"
    return train_argv(shared.data, tmp / "model", "--model", "nasnet", "--backbone", "resnet10t", "--backbone-weights",
                      str(missing)), missing


@case("not a readable weights file")
def train_with_a_corrupt_weights_file(tmp, shared, monkeypatch):
    broken = tmp / "resnet10t.safetensors"
    broken.write_bytes(b"\x00" * 40)
    return train_argv(shared.data, tmp / "model", "--model", "spatial-mlp", "--backbone-weights", str(broken)), broken


@case("no camera 'wrist'")
def train_on_a_camera_the_demos_lack(tmp, shared, monkeypatch):
    return (train_argv(shared.data, tmp / "model", "--model", "spatial-mlp", "--random-init", "--cameras", "main,wrist"),
            "wrist")


@case("unknown option(s) timing_weight for fcn")
def train_an_option_of_another_model(tmp, shared, monkeypatch):
    return train_argv(shared.data, tmp / "model", "--timing-weight", "2"), "timing_weight"


@case("invalid model option width=0")
def train_a_model_option_out_of_range(tmp, shared, monkeypatch):
    return train_argv(shared.data, tmp / "model", "--width", "0"), "width"


@case("unknown model 'nope'")
def train_unknown_model(tmp, shared, monkeypatch):
    return ["train", str(shared.data), "--model", "nope", "--out", str(tmp / "model")], "nope"


@case("adapts to a target domain")
def train_domain_adaptation_without_target(tmp, shared, monkeypatch):
    return train_argv(shared.data, tmp / "model", "--model", "dann"), "--target"


@case("is a file")
def train_out_under_a_file(tmp, shared, monkeypatch):
    (tmp / "notes.txt").write_text("mine")
    return train_argv(shared.data, tmp / "notes.txt" / "model"), tmp / "notes.txt"


@case("cannot write in")
def train_out_in_read_only_folder(tmp, shared, monkeypatch):
    (tmp / "locked").mkdir()
    original = tempfile.mkdtemp

    def guarded(*args, dir=None, **kwargs):
        if dir is not None and Path(dir) == tmp / "locked":
            raise PermissionError(13, "Permission denied", str(dir))
        return original(*args, dir=dir, **kwargs)

    monkeypatch.setattr(tempfile, "mkdtemp", guarded)
    return train_argv(shared.data, tmp / "locked" / "model"), tmp / "locked"


@case("did not write")
def train_out_a_users_folder(tmp, shared, monkeypatch):
    (tmp / "mine").mkdir()
    (tmp / "mine" / "thesis.tex").write_text("precious")
    return train_argv(shared.data, tmp / "mine"), tmp / "mine"


@case("did not write")
def train_overwrite_a_users_folder(tmp, shared, monkeypatch):
    (tmp / "mine").mkdir()
    (tmp / "mine" / "thesis.tex").write_text("precious")
    return train_argv(shared.data, tmp / "mine", "--overwrite"), tmp / "mine"


@case("did not write")
def train_out_whose_manifest_is_a_fifo(tmp, shared, monkeypatch):
    (tmp / "out").mkdir()
    os.mkfifo(tmp / "out" / ".tasksuccess.json")  # read to learn what made the folder, it would block forever
    return train_argv(shared.data, tmp / "out"), tmp / "out"


@case("already holds a model; pass --overwrite")
def train_out_an_existing_model(tmp, shared, monkeypatch):
    return train_argv(shared.data, model_copy(tmp, shared)), tmp / "model"


@case("holds a tasksuccess demos folder, not a model folder")
def train_overwrite_the_data(tmp, shared, monkeypatch):
    data = demo_copy(tmp, shared)
    return train_argv(data, data, "--overwrite"), data


# ---- saved models ------------------------------------------------------------------------------


@case("no such model folder")
def model_missing(tmp, shared, monkeypatch):
    return predict_with(tmp / "missing", shared)


@case("holds no saved model")
def model_folder_empty(tmp, shared, monkeypatch):
    (tmp / "model").mkdir()
    return predict_with(tmp / "model", shared)


def model_json_text(tmp, shared, text: str):
    model = model_copy(tmp, shared)
    (model / "model.json").write_text(text)
    return predict_with(model, shared)[0], model / "model.json"


@case("not valid JSON")
def model_json_not_json(tmp, shared, monkeypatch):
    return model_json_text(tmp, shared, '{"format_version": 2,')


@case("expected a JSON object")
def model_json_a_list(tmp, shared, monkeypatch):
    return model_json_text(tmp, shared, "[2]")


@case("is not a regular file")
def model_json_a_folder(tmp, shared, monkeypatch):
    model = model_copy(tmp, shared)
    (model / "model.json").unlink()
    (model / "model.json").mkdir()
    return predict_with(model, shared)[0], model / "model.json"


def edited(*path_and_value):
    """An edit of model.json: set the field at `path` (keys) to `value`, or delete it with `...`."""
    *keys, value = path_and_value

    def edit(description):
        for key in keys[:-1]:
            description = description[key]
        if value is ...:
            del description[keys[-1]]
        else:
            description[keys[-1]] = value

    return edit


for name, edit, expect in [
    ("format_version_text", edited("format_version", "2"), "format_version must be a whole number, got '2'"),
    ("format_version_old", edited("format_version", 1), "saved with model format 1"),
    ("threshold_two", edited("threshold", 2), "threshold must be a number from 0 to 1, got 2"),
    ("threshold_negative", edited("threshold", -1), "threshold must be a number from 0 to 1, got -1"),
    ("threshold_text", edited("threshold", "abc"), "threshold must be a number from 0 to 1, got 'abc'"),
    ("threshold_null", edited("threshold", None), "threshold must be a number from 0 to 1, got None"),
    ("threshold_edited_alone", edited("threshold", 0.3), "threshold must be thresholds.frame"),
    ("thresholds_frame_two", edited("thresholds", "frame", 2), "thresholds.frame must be a number from 0 to 1"),
    ("thresholds_missing", edited("thresholds", ...), "thresholds must be a JSON object"),
    ("image_size_fraction", edited("preprocessing", "image_size", 64.5), "image_size must be a whole number"),
    ("image_size_huge", edited("preprocessing", "image_size", 100000), "image_size must be a whole number"),
    ("image_size_unknown_key", edited("preprocessing", "mean", [0.5]), "preprocessing"),
    ("training_text", edited("training", "a string"), "training must be a JSON object"),
    ("model_name_unknown", edited("model_name", "nope"), "unknown model 'nope'"),
    ("model_name_number", edited("model_name", 3), "model_name must be a model name"),
    ("members_zero", edited("members", 0), "members must be a whole number from 1"),
    ("decoder_unknown", edited("decoder", "bogus"), "decoder must be one of frame, filter"),
    ("calibration_negative_scale", edited("calibration", "scale", -1.0), "calibration: calibration scale must be positive"),
    ("calibration_text_scale", edited("calibration", "scale", "abc"), "calibration:"),
    ("calibration_missing", edited("calibration", ...), "calibration must be a JSON object"),
    ("decoder_states_text", edited("decoder_states", "on"), "decoder_states must be a JSON object"),
    ("decoder_states_filter_text", edited("decoder_states", "filter", "on"),
     "decoder_states.filter must be a JSON object, got 'on'"),
    ("decoder_states_filter_bad_rate", edited("decoder_states", "filter", {"to_success": 2, "to_failure": 0.1,
                                                                           "initial_success": 0.1, "prior": 0.2}),
     "decoder_states.filter: temporal filter to_success"),
    ("decoder_states_unknown", edited("decoder_states", "smooth", {}),
     "decoder_states.smooth: unknown decoder 'smooth'"),
]:
    def setup(tmp, shared, monkeypatch, edit=edit):
        model = model_copy(tmp, shared, edit)
        return predict_with(model, shared)[0], model / "model.json"

    setup.__name__ = f"model_json_{name}"
    case(expect)(setup)


@case("the weights were trained with preprocessing {'image_size': 64} but model.json says {'image_size': 96}")
def model_json_image_size_edited(tmp, shared, monkeypatch):
    model = model_copy(tmp, shared, edited("preprocessing", "image_size", 96))
    return predict_with(model, shared)[0], model / "model.safetensors"


@case("holds the weights of 2 networks but model.json's members says 5")
def model_json_members_more_than_saved(tmp, shared, monkeypatch):
    model = model_copy(tmp, shared, edited("members", 5))
    return predict_with(model, shared)[0], model / "model.safetensors"


@case("not a readable safetensors file")
def weights_corrupt(tmp, shared, monkeypatch):
    model = model_copy(tmp, shared)
    (model / "model.safetensors").write_bytes(b"\x00" * 64)
    return predict_with(model, shared)[0], model / "model.safetensors"


@case("not a readable safetensors file")
def weights_empty(tmp, shared, monkeypatch):
    model = model_copy(tmp, shared)
    (model / "model.safetensors").write_bytes(b"")
    return predict_with(model, shared)[0], model / "model.safetensors"


@case("holds NaN or infinite values")
def weights_nan(tmp, shared, monkeypatch):
    from safetensors import safe_open

    model = model_copy(tmp, shared)
    path = model / "model.safetensors"
    with safe_open(str(path), framework="pt") as file:
        metadata = file.metadata()
    state = load_file(str(path))
    key = next(key for key, value in state.items() if value.is_floating_point() and value.numel() > 1)
    state[key] = torch.full_like(state[key], float("nan"))
    save_file(state, str(path), metadata=metadata)
    return predict_with(model, shared)[0], key


for name in ("model.json", "model.safetensors", "quantisation_frames.npy"):
    def setup(tmp, shared, monkeypatch, name=name):
        """A FIFO would block every load forever: refused before it is opened."""
        model = model_copy(tmp, shared)
        (model / name).unlink()
        os.mkfifo(model / name)
        return predict_with(model, shared)[0], model / name

    setup.__name__ = f"{name.replace('.', '_')}_a_fifo"
    case("is not a regular file")(setup)


# ---- predict, evaluate and adapt ---------------------------------------------------------------


for command, value in [("predict", "0"), ("predict", "-1"), ("evaluate", "0")]:
    def setup(tmp, shared, monkeypatch, command=command, value=value):
        where = shared.frames if command == "predict" else shared.data
        return [command, str(shared.model), str(where), "--batch-size", value], "--batch-size"

    setup.__name__ = f"{command}_batch_size_{value}"
    case("error: argument --batch-size", code=2)(setup)

for value in ["0", "-1", "2.5", "two"]:  # the API refuses the same (core/hardware.py, check_threads)
    def setup(tmp, shared, monkeypatch, value=value):
        return predict_with(shared.model, shared, "--threads", value)[0], "--threads"

    setup.__name__ = f"predict_threads_{value}"
    case("error: argument --threads", code=2)(setup)


@case("already exists; pass --overwrite")
def predict_out_an_existing_file(tmp, shared, monkeypatch):
    (tmp / "results.csv").write_text("my own results\n")
    return predict_with(shared.model, shared, "--out", str(tmp / "results.csv"))[0], tmp / "results.csv"


@case("was not written by tasksuccess")
def predict_out_over_model_json(tmp, shared, monkeypatch):
    model = model_copy(tmp, shared)
    return predict_with(model, shared, "--out", str(model / "model.json"), "--overwrite")[0], model / "model.json"


@case("is a file")
def predict_out_under_a_file(tmp, shared, monkeypatch):
    (tmp / "notes.txt").write_text("mine")
    return predict_with(shared.model, shared, "--out", str(tmp / "notes.txt" / "p.csv"))[0], tmp / "notes.txt"


@case("is a folder")
def predict_out_a_folder(tmp, shared, monkeypatch):
    return predict_with(shared.model, shared, "--out", str(tmp))[0], tmp


def evaluate_argv(shared, report: Path, *extra: str) -> list[str]:
    return ["evaluate", str(shared.model), str(shared.data), "--report", str(report), "--no-progress", *extra]


@case("did not write")
def evaluate_report_a_users_folder(tmp, shared, monkeypatch):
    (tmp / "mine").mkdir()
    (tmp / "mine" / "table.txt").write_text("my table")
    return evaluate_argv(shared, tmp / "mine"), tmp / "mine"


@case("did not write")
def evaluate_report_overwrite_a_users_folder(tmp, shared, monkeypatch):
    (tmp / "mine").mkdir()
    (tmp / "mine" / "table.txt").write_text("my table")
    return evaluate_argv(shared, tmp / "mine", "--overwrite"), tmp / "mine"


@case("already holds a report; pass --overwrite")
def evaluate_report_an_existing_report(tmp, shared, monkeypatch):
    assert main(evaluate_argv(shared, tmp / "report")) == 0
    return evaluate_argv(shared, tmp / "report"), tmp / "report"


@case("is a file")
def evaluate_report_under_a_file(tmp, shared, monkeypatch):
    (tmp / "notes.txt").write_text("mine")
    return evaluate_argv(shared, tmp / "notes.txt" / "report"), tmp / "notes.txt"


@case("needs labelled demos")
def evaluate_unlabelled_frames(tmp, shared, monkeypatch):
    return ["evaluate", str(shared.model), str(shared.frames), "--no-progress"], "no labels"


@case("did not write")
def adapt_out_a_users_folder(tmp, shared, monkeypatch):
    (tmp / "mine").mkdir()
    (tmp / "mine" / "notes.txt").write_text("mine")
    return ["adapt", str(shared.model), str(shared.frames), "--out", str(tmp / "mine")], tmp / "mine"


# ---- demos synth and sim -----------------------------------------------------------------------


@case("fps must be from 5")
def sim_fps_too_low(tmp, shared, monkeypatch):
    return ["demos", "sim", "--task", "drawer-close", "--fps", "0.01", "--out", str(tmp / "sim")], "0.01"


@case("unknown simulator task 'nope'")
def sim_unknown_task(tmp, shared, monkeypatch):
    return ["demos", "sim", "--task", "nope", "--out", str(tmp / "sim")], "nope"


@case("error: argument --seed", code=2)
def sim_negative_seed(tmp, shared, monkeypatch):
    return ["demos", "sim", "--task", "drawer-close", "--seed", "-1", "--out", str(tmp / "sim")], "--seed"


@case("error: argument --demos", code=2)
def synth_no_demos(tmp, shared, monkeypatch):
    return ["demos", "synth", "--demos", "0", "--out", str(tmp / "synth")], "--demos"


@case("error: argument --size", code=2)
def synth_tiny_frames(tmp, shared, monkeypatch):
    return ["demos", "synth", "--size", "5", "--out", str(tmp / "synth")], "--size"


@case("did not write")
def synth_out_a_users_folder(tmp, shared, monkeypatch):
    (tmp / "mine").mkdir()
    (tmp / "mine" / "notes.txt").write_text("mine")
    return ["demos", "synth", "--out", str(tmp / "mine")], tmp / "mine"


test_bad_input = catalogue.test()


def test_the_catalogue_is_large():
    assert len(catalogue.cases) >= 60
