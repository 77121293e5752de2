"""INT8 post-training quantisation in OpenVINO (NNCF): its speed, and whether it keeps the decisions. Issue 25, part 1.

Speed (`--speed`): untrained `t-fcn` (EfficientNet-Lite0 trunk, the default) and
`t-fcn-adda` (the paper's trunk), one network and three, at 160x160 on this machine's
cores: OpenVINO fp32 on the classifier's ONNX export against bf16 (where the CPU has it)
and the same graph quantised to INT8 by NNCF as the `openvino-int8` backend does (the encoder in INT8, the heads in
fp32; quantised on 64 random frames; speed does not depend on the data),
images per second at batch 1 and 32, the median of `--rounds` interleaved rounds.

Decisions (`--decisions`): at `make demo`'s settings (96 px, 40 epochs, 3 members, 5
train-look demos and 5 unlabelled demos of the `unseen` look; the reliability
benchmark's recorded demos) on chosen-on and held-out cells, through the library's
`openvino` and `openvino-int8` backends: NNCF quantises on the 64 quantisation frames that
`fit` keeps (half labelled train-look frames, half unlabelled target frames), never on
test frames; both then decide the 5 unseen-look test demos at the model's own frame
threshold. Reported: the share of test frames whose decision INT8 keeps (the bar
`bf16_check` sets is 0.995), the same on the quantisation frames (what the backend
measures itself), ACC and F1 of each. Results are cached per cell in `--out` (resumable).

    TASKSUCCESS_CACHE=/tmp/cache .venv/bin/python benchmarks/int8_quantisation.py --speed
    MUJOCO_GL=egl .venv/bin/python benchmarks/int8_quantisation.py --decisions --out runs/int8.json

Needs NNCF: `pip install 'tasksuccess[int8]'` (`make test` installs it).
"""

from __future__ import annotations

import argparse
import io
import json
import time
from pathlib import Path

import numpy as np
import torch

from tasksuccess.classifier import SuccessClassifier
from tasksuccess.evaluation.text_tables import format_table
from tasksuccess.export.onnx import onnx_bytes
from tasksuccess.core.hardware import cpu_has_fast_bf16
from tasksuccess.inference.openvino_int8_backend import encoder_name, quantised
from tasksuccess.models import model_spec
from tasksuccess.core.preprocessing import Preprocessing

CELLS = {"chosen-on": ("drawer-open", "window-close", "button-press-topdown"), "held-out": ("dial-turn", "coffee-push")}
QUANTISATION_FRAMES = 64


def compiled_model(classifier, quantisation_frames: np.ndarray | None, hint: str = "f32"):
    """The classifier's ONNX export compiled by OpenVINO (`hint`: its INFERENCE_PRECISION_HINT), quantised to INT8
    first when quantisation frames (float N x 3 x S x S in [0, 1]) are given."""
    from tasksuccess.inference.openvino_backend import import_openvino

    openvino = import_openvino()

    core = openvino.Core()
    model = core.read_model(io.BytesIO(onnx_bytes(classifier)))
    if quantisation_frames is not None:  # as the openvino-int8 backend quantises: the encoder in INT8, the heads in fp32
        model = quantised(model, quantisation_frames, encoder_name(classifier.networks[0]))
    return core.compile_model(model, "CPU", {"PERFORMANCE_HINT": "LATENCY", "INFERENCE_PRECISION_HINT": hint})


def rate(request, images: np.ndarray, batch: int) -> float:
    request.infer({"images": images[:batch]})  # warm-up
    started = time.perf_counter()
    for start in range(0, len(images), batch):
        request.infer({"images": images[start : start + batch]})
    return len(images) / (time.perf_counter() - started)


def speed_rows(rounds: int, frame_count: int) -> list[dict]:
    torch.manual_seed(0)
    images = np.random.default_rng(0).random((frame_count, 3, 160, 160), dtype=np.float32)
    quantisation_frames = np.random.default_rng(1).random((QUANTISATION_FRAMES, 3, 160, 160), dtype=np.float32)
    requests, bf16 = {}, [("bf16", None, "bf16")] if cpu_has_fast_bf16() else []
    for model in ("t-fcn", "t-fcn-adda"):
        spec = model_spec(model)
        config = spec.make_config(image_size=160)
        for members in (1, 3):
            classifier = SuccessClassifier([spec.build(config) for _ in range(members)], model, Preprocessing(160),
                                           model_config=config, precision="fp32")
            for precision, frames, hint in (("fp32", None, "f32"), ("int8", quantisation_frames, "f32"), *bf16):
                requests[(model, members, precision)] = compiled_model(classifier, frames, hint).create_infer_request()
    rates: dict[tuple, list[float]] = {}
    for _ in range(rounds):
        for key, request in requests.items():
            for batch in (1, 32):
                rates.setdefault((*key, batch), []).append(rate(request, images, batch))
    rows = []
    for (model, members, precision, batch), measured in rates.items():
        baseline = np.median(rates[(model, members, "fp32", batch)])
        rows.append({"model": model, "members": members, "precision": precision, "batch": batch,
                     "images / s": float(np.median(measured)), "vs fp32": float(np.median(measured) / baseline)})
    return rows


def decision_rows(out: Path, data_root: Path) -> list[dict]:
    from reliability_data import SIZE, load_cell

    from tasksuccess.evaluation import evaluate
    from tasksuccess.training import fit

    done = json.loads(out.read_text()) if out.exists() else {}
    for split, tasks in CELLS.items():
        for task in tasks:
            key = f"{task}/unseen/t-fcn"
            if key in done:
                continue
            train, target, test = load_cell(data_root, task, 0, "unseen")
            classifier = fit("t-fcn", train, target=target, image_size=SIZE, epochs=40, seed=0, progress=False)
            row = {"split": split, "task": task, "look": "unseen", "threshold": classifier.threshold_for("frame")}
            decisions = {}
            for backend, asked in (("openvino", "fp32"), ("openvino", "bf16"), ("openvino-int8", "fp32")):
                classifier.precision = asked
                classifier.use_backend(backend)
                precision = classifier.backend.precision
                if precision in decisions:
                    continue  # bf16 asked on a CPU without it: fp32 again
                decisions[precision] = np.concatenate([classifier.predict(demo.frames, decoder="frame") for demo in test])
                pooled = evaluate(classifier, test, progress=False).pooled
                row[f"ACC {precision}"], row[f"F1 {precision}"] = pooled["accuracy"], pooled["f1"]
            row["int8 kept, quantisation frames"] = classifier.backend.decision_agreement
            row["int8 kept, test frames"] = float((decisions["fp32"] == decisions["int8"]).mean())
            if "bf16" in decisions:
                row["bf16 kept, test frames"] = float((decisions["fp32"] == decisions["bf16"]).mean())
            done[key] = row
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(json.dumps(done, indent=2))
            print(f"{key}: done", flush=True)
    return [done[f"{task}/unseen/t-fcn"] for tasks in CELLS.values() for task in tasks]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speed", action="store_true")
    parser.add_argument("--decisions", action="store_true")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--frames", type=int, default=64)
    parser.add_argument("--out", default="runs/int8.json")
    parser.add_argument("--data", default="runs/bench-reliability/data")
    args = parser.parse_args()
    if args.speed:
        rows = speed_rows(args.rounds, args.frames)
        print(f"{torch.get_num_threads()} threads, 160x160, OpenVINO, median of {args.rounds} rounds")
        print(format_table(rows, list(rows[0]), digits=2))
    if args.decisions:
        rows = decision_rows(Path(args.out), Path(args.data))
        print(format_table(rows, list(rows[0]), digits=3,
                           title="t-fcn at make demo's settings, unseen look: ACC and F1 through the decoder in use, "
                                 "kept: frame decisions at the model's frame threshold equal to OpenVINO fp32's"))


if __name__ == "__main__":
    main()
