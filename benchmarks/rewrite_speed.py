"""What the pooled-first rewrite of the paper's blocks (inference/rewrites.py) buys: one untrained `t-fcn-adda`
network at 160x160, the training graph against the rewritten copy, in eager PyTorch and in OpenVINO (fp32) on the
ONNX export of each; images per second, the median of `--rounds` rounds that visit every variant in turn.

    TASKSUCCESS_CACHE=/tmp/cache .venv/bin/python benchmarks/rewrite_speed.py > benchmarks/rewrite-speed-fifth.txt
"""

from __future__ import annotations

import argparse
import io
import time
from unittest import mock

import numpy as np
import torch

from tasksuccess.classifier import SuccessClassifier
from tasksuccess.evaluation.text_tables import format_table
from tasksuccess.export.onnx import onnx_bytes
from tasksuccess.inference.openvino_backend import import_openvino
from tasksuccess.inference.rewrites import inference_copy
from tasksuccess.models import model_spec
from tasksuccess.core.preprocessing import Preprocessing

openvino = import_openvino()  # telemetry off, as the library imports it


def rate(run, images: torch.Tensor, batch: int) -> float:
    run(images[:batch])  # warm-up
    started = time.perf_counter()
    for start in range(0, len(images), batch):
        run(images[start : start + batch])
    return len(images) / (time.perf_counter() - started)


def openvino_runner(model: bytes):
    core = openvino.Core()
    compiled = core.compile_model(core.read_model(io.BytesIO(model)), "CPU",
                                  {"PERFORMANCE_HINT": "LATENCY", "INFERENCE_PRECISION_HINT": "f32"})
    request = compiled.create_infer_request()
    return lambda images: request.infer({"images": images.numpy()})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--frames", type=int, default=64)
    args = parser.parse_args()
    torch.manual_seed(0)
    spec = model_spec("t-fcn-adda")
    config = spec.make_config(image_size=160)
    network = spec.build(config).eval().to(memory_format=torch.channels_last)
    classifier = SuccessClassifier([network], "t-fcn-adda", Preprocessing(160), model_config=config, precision="fp32")
    rewritten = inference_copy(network).to(memory_format=torch.channels_last)
    with mock.patch("tasksuccess.inference.rewrites.inference_copy", lambda module: module):
        plain_model = onnx_bytes(classifier)
    variants = {
        ("torch", "training graph"): lambda images: network(images),
        ("torch", "pooled first"): lambda images: rewritten(images),
        ("openvino", "training graph"): openvino_runner(plain_model),
        ("openvino", "pooled first"): openvino_runner(onnx_bytes(classifier)),
    }
    images = torch.rand(args.frames, 3, 160, 160).contiguous(memory_format=torch.channels_last)
    rates: dict[tuple, list[float]] = {}
    with torch.inference_mode():
        for _ in range(args.rounds):
            for (backend, graph), run in variants.items():
                for batch in (1, 32):
                    rates.setdefault((backend, graph, batch), []).append(rate(run, images, batch))
    rows = [{"backend": backend, "graph": graph, "batch": batch, "images / s": float(np.median(measured))}
            for (backend, graph, batch), measured in rates.items()]
    print(f"{torch.get_num_threads()} threads, t-fcn-adda at 160x160, fp32, median of {args.rounds} rounds")
    print(format_table(rows, list(rows[0]), digits=1))


if __name__ == "__main__":
    main()
