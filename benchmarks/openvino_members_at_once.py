"""The default three networks on OpenVINO: one compiled graph (the backend's way) or three models run at once.

Issue 40, part 1 asks 150 frames/s of the default model at 160 px on AVX2. The backend compiles
the three fold networks into one graph and calls it once per frame; this times that bare call
beside three models compiled apart, each on 1 or 2 threads, started together (`start_async`,
one per core) or in turn, and one network alone. Untrained networks (speed does not depend
on the weights), one uint8 frame per call, median of 3 rounds of 300 calls.

    MUJOCO_GL=egl .venv/bin/python benchmarks/openvino_members_at_once.py 160
"""

from __future__ import annotations

import io
import sys
import time

import tasksuccess  # noqa: F401 - first, as a user's program imports it

import numpy as np
from inference_speed import build_classifier

from tasksuccess.export.onnx import onnx_bytes
from tasksuccess.inference.openvino_backend import import_openvino, reading_pixels


def calls_per_second(call, calls: int = 300) -> float:
    for _ in range(20):
        call()
    started = time.perf_counter()
    for _ in range(calls):
        call()
    return calls / (time.perf_counter() - started)


def main() -> None:
    size = int(sys.argv[1]) if len(sys.argv) > 1 else 160
    openvino = import_openvino()
    core = openvino.Core()
    three = build_classifier("t-fcn", size, 3)
    singles = [build_classifier("t-fcn", size, 1) for _ in range(3)]
    for single, network in zip(singles, three.networks):
        single.networks[0].load_state_dict(network.state_dict())

    def request(classifier, **config):
        model = reading_pixels(openvino, core.read_model(io.BytesIO(onnx_bytes(classifier))))
        return core.compile_model(model, "CPU", {"PERFORMANCE_HINT": "LATENCY", **config}).create_infer_request()

    frame = {"images": np.random.default_rng(0).integers(0, 256, (1, 3, size, size), dtype=np.uint8)}
    one_graph, alone = request(three), request(singles[0])
    variants = {"one graph, 2 threads": lambda: one_graph.infer(frame)}
    for threads in (1, 2):
        requests = [request(single, INFERENCE_NUM_THREADS=threads) for single in singles]

        def at_once(requests=requests):
            for each in requests:
                each.start_async(frame)
            for each in requests:
                each.wait()

        def in_turn(requests=requests):
            for each in requests:
                each.infer(frame)

        variants[f"three models at once, {threads} thread each"] = at_once
        variants[f"three models in turn, {threads} thread each"] = in_turn
    variants["one network alone, 2 threads"] = lambda: alone.infer(frame)
    rates: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(3):
        for name, call in variants.items():
            rates[name].append(calls_per_second(call))
    for name, measured in rates.items():
        print(f"{name:40s} {np.median(measured):7.1f} frames/s")


if __name__ == "__main__":
    main()
