"""Per-image inference time on this machine, fp32 and bf16, at several batch sizes, and live (one frame per call).

The sequence models' per-image time includes embedding each frame once and reading
its window; "stream" is `classifier.stream().update(frame)`, what an RL loop calls.

    .venv/bin/python benchmarks/inference_speed.py [--image-size 160] [--frames 256] [--models fcn transformer]
    .venv/bin/python benchmarks/inference_speed.py --frames 32 --models nasnet nasnet:resnet18 spatial-mlp

Backbone models (`nasnet`, `nasnet:BACKBONE`, `spatial-mlp`) run at their backbone's own input size
(NASNet-A Large 331, resnet18 224, resnet10t 176), with random weights (the time does not depend on them).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from tasksuccess.classifier import SuccessClassifier
from tasksuccess.evaluation.report import format_table
from tasksuccess.hardware import autocast, cpu_has_fast_bf16
from tasksuccess.models import model_spec
from tasksuccess.models.backbone import BackboneConfig
from tasksuccess.preprocessing import Preprocessing


def seconds_per_image(classifier: SuccessClassifier, frames: np.ndarray, batch_size: int, dtype) -> float:
    device = torch.device(classifier.device)
    with autocast(device, dtype):
        classifier.predict_proba(frames[:batch_size], batch_size=batch_size)  # warm-up
        started = time.perf_counter()
        classifier.predict_proba(frames, batch_size=batch_size)
    return (time.perf_counter() - started) / len(frames)


def seconds_per_stream_update(classifier: SuccessClassifier, frames: np.ndarray, dtype) -> float:
    device = torch.device(classifier.device)
    stream = classifier.stream()
    with autocast(device, dtype):
        stream.update(frames[0])  # warm-up
        stream.reset()
        started = time.perf_counter()
        for frame in frames:
            stream.update(frame)
    return (time.perf_counter() - started) / len(frames)


def build_classifier(name: str, image_size: int) -> SuccessClassifier:
    """A classifier with one untrained network; `nasnet:resnet18` is nasnet with that backbone."""
    model, _, backbone = name.partition(":")
    spec = model_spec(model)
    if issubclass(spec.config, BackboneConfig):
        options = {"backbone": backbone} if backbone else {}
        config = spec.make_config(**options, **({"cameras": "main"} if hasattr(spec.config, "cameras") else {}))
    else:
        config = spec.make_config(image_size=image_size)
    return SuccessClassifier(spec.build(config), model, Preprocessing(config.image_size), model_config=config)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--image-size", type=int, default=160)
    parser.add_argument("--frames", type=int, default=256)
    parser.add_argument("--models", nargs="+", default=["fcn", "t-fcn", "attention-rnn", "transformer"])
    args = parser.parse_args()
    frames = np.random.default_rng(0).integers(0, 256, (args.frames, 240, 320, 3), dtype=np.uint8)
    rows = []
    precisions = [("fp32", None)] + ([("bf16", torch.bfloat16)] if cpu_has_fast_bf16() else [])
    for name in args.models:
        classifier = build_classifier(name, args.image_size)
        for label, dtype in precisions:
            for batch_size in (1, 16, 64, "stream"):
                seconds = (seconds_per_stream_update(classifier, frames, dtype) if batch_size == "stream"
                           else seconds_per_image(classifier, frames, batch_size, dtype))
                rows.append({"model": name, "input": classifier.preprocessing.image_size, "precision": label, "batch": batch_size, "ms / image": 1000 * seconds,
                             "images / s": 1 / seconds})
    print(f"{torch.get_num_threads()} threads, 320x240 frames resized to the input size")
    print(format_table(rows, list(rows[0]), digits=2))


if __name__ == "__main__":
    main()
