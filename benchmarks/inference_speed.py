"""Per-image inference time of FCN and T-FCN on this machine, fp32 and bf16, at several batch sizes.

    .venv/bin/python benchmarks/inference_speed.py [--image-size 160] [--frames 256]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from tasksuccess.classifier import SuccessClassifier
from tasksuccess.evaluation.report import format_table
from tasksuccess.models import build_network
from tasksuccess.preprocessing import Preprocessing
from tasksuccess.training.hardware import autocast, cpu_has_fast_bf16


def seconds_per_image(classifier: SuccessClassifier, frames: np.ndarray, batch_size: int, dtype) -> float:
    device = torch.device(classifier.device)
    with autocast(device, dtype):
        classifier.predict_proba(frames[:batch_size], batch_size=batch_size)  # warm-up
        started = time.perf_counter()
        classifier.predict_proba(frames, batch_size=batch_size)
    return (time.perf_counter() - started) / len(frames)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--image-size", type=int, default=160)
    parser.add_argument("--frames", type=int, default=256)
    args = parser.parse_args()
    frames = np.random.default_rng(0).integers(0, 256, (args.frames, 240, 320, 3), dtype=np.uint8)
    rows = []
    precisions = [("fp32", None)] + ([("bf16", torch.bfloat16)] if cpu_has_fast_bf16() else [])
    for name in ("fcn", "t-fcn"):
        classifier = SuccessClassifier(build_network(name, args.image_size), name, Preprocessing(args.image_size))
        for label, dtype in precisions:
            for batch_size in (1, 16, 64):
                milliseconds = 1000 * seconds_per_image(classifier, frames, batch_size, dtype)
                rows.append({"model": name, "precision": label, "batch": batch_size, "ms / image": milliseconds,
                             "images / s": 1000 / milliseconds})
    print(f"{torch.get_num_threads()} threads, 320x240 frames resized to {args.image_size}x{args.image_size}")
    print(format_table(rows, list(rows[0]), digits=2))


if __name__ == "__main__":
    main()
