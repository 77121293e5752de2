"""One t-fcn network's inference speed on the paper's trunk and on the EfficientNet-Lite0 trunk.

Frames per second through `stream().update` (one frame per call, what `SuccessReward`
calls each step) and `predict_proba` at batch 32, untrained networks (speed does not
depend on the weights), at 96 and 160 px, fp32 and (where the CPU computes it fast) bf16.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/trunk_speed.py
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from inference_speed import images_per_second

from tasksuccess.classifier import SuccessClassifier
from tasksuccess.evaluation.text_tables import format_table
from tasksuccess.core.hardware import cpu_has_fast_bf16
from tasksuccess.models import model_spec
from tasksuccess.core.preprocessing import Preprocessing


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=64)
    parser.add_argument("--sizes", type=int, nargs="+", default=[96, 160])
    args = parser.parse_args()
    spec, rows = model_spec("t-fcn"), []
    precisions = ["fp32", "bf16"] if cpu_has_fast_bf16() else ["fp32"]
    for size in args.sizes:
        frames = np.random.default_rng(0).integers(0, 256, (args.frames, size, size, 3), dtype=np.uint8)
        for trunk in ("paper", "efficientnet-lite0"):
            config = spec.make_config(image_size=size, trunk=trunk)
            torch.manual_seed(0)
            network = spec.build(config)
            for precision in precisions:
                classifier = SuccessClassifier(network, "t-fcn", Preprocessing(size), model_config=config,
                                               precision=precision)
                rows.append({"input": size, "trunk": trunk, "precision": precision,
                             "parameters (M)": sum(p.numel() for p in network.parameters()) / 1e6,
                             "stream frames / s": images_per_second(classifier, frames, "stream"),
                             "batch 32 frames / s": images_per_second(classifier, frames, 32)})
    print(f"torch threads: {torch.get_num_threads()}")
    print(format_table(rows, list(rows[0])))


if __name__ == "__main__":
    main()
