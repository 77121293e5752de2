"""Inference and training speed on this machine through every backend, and bf16's accuracy against fp32.

Speed: images per second of each model through every inference backend (eager
PyTorch fp32 and bf16, ONNX Runtime, OpenVINO, optionally torch.compile), for one
network and for ensembles (`--members 1 3`: fit's default is 3), at batch 1 (one
`predict_proba` call per frame), batch 32, and "stream" (one
`classifier.stream().update(frame)` per frame, what `SuccessReward` calls each
step) beside "bare" (the engine's own call on a ready one-frame input, with nothing of
the library around it: OpenVINO's infer request, ONNX Runtime's session, the networks'
forward; "stream / bare" is what the library's stream keeps of it); `--busy N` also times the stream beside N processes that each keep a core
busy, with the backend on every core, on one (`threads=1`) and on the free ones (`threads="auto"`, prepared beside them). Each figure is the
median of `--rounds` rounds that visit every variant in turn. Frames are already at
the model's input size (as `make_env(size=160)` gives); a sequence model's time
includes embedding the frame and reading its window. Each row's ratio is to quiet
eager fp32 PyTorch on one network at the same batch, in the same run.

Accuracy (`--accuracy`): t-fcn and t-fcn-adda trained at 160x160 on simulator demos
(5 train-look demos, 5 unlabelled unseen-look target demos, 5 unseen-look test
demos per task), scored on the test demos in fp32 and in bf16 at the model's own
threshold; also training images per second from the fit record. Results are
cached per (task, model) in `--out`, so a rerun resumes.

    .venv/bin/python benchmarks/inference_speed.py
    .venv/bin/python benchmarks/inference_speed.py --models t-fcn --members 1 3 --busy 2
    .venv/bin/python benchmarks/inference_speed.py --models t-fcn t-fcn-adda --compile --profile
    MUJOCO_GL=egl .venv/bin/python benchmarks/inference_speed.py --accuracy --out runs/bf16-accuracy.json
    .venv/bin/python benchmarks/inference_speed.py --frames 32 --models nasnet nasnet:resnet18 spatial-mlp
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import torch

from tasksuccess.classifier import SuccessClassifier
from tasksuccess.evaluation.text_tables import format_table
from tasksuccess.core.hardware import cpu_has_fast_bf16
from tasksuccess.models import model_spec
from tasksuccess.models.backbone import BackboneConfig
from tasksuccess.core.preprocessing import Preprocessing

FRAME_MODELS = ["fcn", "t-fcn", "dann", "adda", "t-fcn-adda"]
DEFAULT_THREADS = torch.get_num_threads()
SEQUENCE_MODELS = ["attention-rnn", "transformer"]


def build_classifier(name: str, image_size: int, members: int) -> SuccessClassifier:
    """A classifier of untrained networks (speed does not depend on the weights); `nasnet:resnet18` names a backbone."""
    model, _, backbone = name.partition(":")
    spec = model_spec(model)
    if issubclass(spec.config, BackboneConfig):
        options = {"backbone": backbone} if backbone else {}
        config = spec.make_config(**options, **({"cameras": "main"} if model == "spatial-mlp" else {}))
    else:
        config = spec.make_config(image_size=image_size)
    networks = [spec.build(config) for _ in range(members)]
    return SuccessClassifier(networks, model, Preprocessing(config.image_size), model_config=config)


def bare_call(classifier: SuccessClassifier, frame: np.ndarray):
    """The backend's engine called on one frame already in its input form (uint8 pixels for OpenVINO, which scales
    inside its graph; float [0, 1] elsewhere)."""
    backend, pixels = classifier.backend, classifier.preprocessing.resize(frame[None])
    if backend.name.startswith("openvino"):
        feed = {"images": np.ascontiguousarray(pixels.numpy())}
        return lambda: backend.request.infer(feed)
    images = Preprocessing.scale(pixels)
    if backend.name == "onnxruntime":
        feed = {"images": np.ascontiguousarray(images.numpy())}
        return lambda: backend.session.run(["member_logits"], feed)
    networks = backend.networks if backend.name == "compiled" else classifier.networks
    bf16 = backend.precision == "bf16"

    def forward():
        with torch.inference_mode(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            return [network.eval()(images) for network in networks]
    return forward


def images_per_second(classifier: SuccessClassifier, frames: np.ndarray, batch) -> float:
    if batch == "bare":
        call = bare_call(classifier, frames[0])
        call()  # warm-up
        started = time.perf_counter()
        for _ in frames:
            call()
        return len(frames) / (time.perf_counter() - started)
    if batch == "stream":
        stream = classifier.stream()
        stream.update(frames[0])  # warm-up
        stream.reset()
        started = time.perf_counter()
        for frame in frames:
            stream.update(frame)
    else:
        classifier.predict_proba(frames[:batch], batch_size=batch)  # warm-up
        started = time.perf_counter()
        for start in range(0, len(frames), batch):
            classifier.predict_proba(frames[start : start + batch], batch_size=batch)
    return len(frames) / (time.perf_counter() - started)


def backend_variants(compiled: bool, reads: str) -> list[tuple[str, str]]:
    """(precision, backend) pairs to time: eager fp32 first (the baseline), then every other backend this model runs in."""
    variants = [("fp32", "torch")] + ([("bf16", "torch")] if cpu_has_fast_bf16() else [])
    if reads == "frame":
        variants += [("fp32", "onnxruntime"), ("fp32", "openvino")] + ([("bf16", "openvino")] if cpu_has_fast_bf16() else [])
        if compiled:
            variants.append(("auto", "compiled"))
    return variants


@contextmanager
def busy_cpu(processes: int):
    """`processes` other processes, each keeping one core busy with single-threaded matrix products."""
    script = "import numpy as np\nm = np.random.rand(256, 256)\nwhile True:\n    m = m @ m; m /= m.max()\n"
    environment = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    workers = [subprocess.Popen([sys.executable, "-c", script], env=environment) for _ in range(processes)]
    try:
        time.sleep(1.0)
        yield
    finally:
        for worker in workers:
            worker.kill()
            worker.wait()


def speed_rows(models: list[str], image_size: int, frame_count: int, members_list: list[int], compiled: bool,
               busy: int, rounds: int) -> list[dict]:
    """Every (members, backend, precision, batch) of each model: the median of `rounds` rounds that visit every
    variant in turn (a shared machine's speed drifts over minutes), with its ratio to eager fp32 PyTorch on one
    network at the same batch. With `busy`, also the stream beside busy processes, on every core and on one."""
    rows = []
    for name in models:
        variants, rates, auto_threads = [], {}, {}
        for members in members_list:
            classifier = build_classifier(name, image_size, members)
            for precision, backend in backend_variants(compiled, classifier.reads):
                for threads in (None, 1, "auto") if busy else (None,):
                    prepared = copy.deepcopy(classifier)
                    prepared.precision = precision
                    if threads != "auto":  # "auto" is prepared beside the busy processes, as a user's load would be
                        prepared.use_backend(backend, threads=threads)
                    variants.append((members, backend, threads, prepared))
        size = variants[0][3].preprocessing.image_size
        frames = np.random.default_rng(0).integers(0, 256, (frame_count, size, size, 3), dtype=np.uint8)
        for _ in range(rounds):
            for members, backend, threads, classifier in variants:
                torch.set_num_threads(DEFAULT_THREADS if threads in (None, "auto") else threads)
                batches = (["stream, busy"] if threads else [1, 32, "stream"] + (["bare"] if classifier.reads == "frame" else [])
                           + (["stream, busy"] if busy else []))
                for batch in batches:
                    if batch == "stream, busy":
                        with busy_cpu(busy):
                            if threads == "auto":
                                classifier.use_backend(backend, threads="auto")
                            rate = images_per_second(classifier, frames[: max(32, frame_count // 4)], "stream")
                    else:
                        rate = images_per_second(classifier, frames, batch)
                    rates.setdefault((members, backend, classifier.backend.precision, threads, batch), []).append(rate)
                    if threads == "auto":
                        auto_threads[(members, backend)] = classifier.backend.options["threads"]
        torch.set_num_threads(DEFAULT_THREADS)
        baseline = {batch: float(np.median(rates[(1, "torch", "fp32", None, batch)]))
                    for batch in (1, 32, "stream", "bare") if (1, "torch", "fp32", None, batch) in rates}
        if "stream" in baseline:
            baseline["stream, busy"] = baseline["stream"]
        for (members, backend, precision, threads, batch), measured in rates.items():
            rate = float(np.median(measured))
            bare = rates.get((members, backend, precision, None, "bare"))
            rows.append({"model": name, "input": size, "members": members, "precision": precision, "backend": backend,
                         "threads": (f"auto ({auto_threads[(members, backend)]})" if threads == "auto"
                                     else threads or DEFAULT_THREADS), "batch": batch, "ms / image": 1000 / rate,
                         "images / s": rate,
                         "x eager fp32, 1 net, quiet": rate / baseline[batch] if batch in baseline else "",
                         "stream / bare": rate / float(np.median(bare)) if batch == "stream" and bare else ""})
    return rows


def profile_stream(name: str, image_size: int) -> str:
    """Where the time of one bf16 stream update goes: the operators that take the most of it."""
    from torch.profiler import ProfilerActivity, profile

    classifier = build_classifier(name, image_size, 1)
    classifier.precision = "bf16" if cpu_has_fast_bf16() else "fp32"
    frames = np.random.default_rng(0).integers(0, 256, (40, image_size, image_size, 3), dtype=np.uint8)
    stream = classifier.stream()
    for frame in frames[:10]:
        stream.update(frame)
    with profile(activities=[ProfilerActivity.CPU], record_shapes=True) as recorded:
        for frame in frames[10:]:
            stream.update(frame)
    return recorded.key_averages(group_by_input_shape=True).table(sort_by="self_cpu_time_total", row_limit=14,
                                                                  max_name_column_width=32, max_shapes_column_width=40)


def accuracy_rows(out: Path, tasks: list[str], epochs: int) -> list[dict]:
    from tasksuccess.evaluation import evaluate
    from tasksuccess.sim import generate
    from tasksuccess.training import fit

    done = json.loads(out.read_text()) if out.exists() else {}
    for task in tasks:
        for model in ("t-fcn", "t-fcn-adda"):
            key = f"{task}/{model}"
            if key in done:
                continue
            train = generate(task, 5, condition="train", seed=0, size=160, progress=False)
            target = generate(task, 5, condition="unseen", seed=1, size=160, progress=False)
            test = generate(task, 5, condition="unseen", seed=2, size=160, progress=False)
            classifier = fit(model, train, target=[demo.without_labels() for demo in target], image_size=160,
                             epochs=epochs, seed=0, progress=False)
            row = {"task": task, "model": model, "epochs": epochs, "threshold": classifier.threshold,
                   "train images / s": classifier.training.image_passes / classifier.training.seconds,
                   "bf16 check agreement": classifier.training.bf16_decision_agreement}
            for precision in ("fp32", "bf16"):
                classifier.precision = precision
                pooled = evaluate(classifier, test, progress=False).pooled
                row[f"ACC {precision}"], row[f"F1 {precision}"] = pooled["accuracy"], pooled["f1"]
            done[key] = row
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(json.dumps(done, indent=2))
            print(f"{key}: done", flush=True)
    return [done[f"{task}/{model}"] for task in tasks for model in ("t-fcn", "t-fcn-adda")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--image-size", type=int, default=160)
    parser.add_argument("--frames", type=int, default=256)
    parser.add_argument("--members", type=int, nargs="+", default=[1], help="networks per classifier (fit's default: 3)")
    parser.add_argument("--busy", type=int, default=0, help="also time the stream beside this many busy processes")
    parser.add_argument("--rounds", type=int, default=3, help="rounds over every variant; each figure is their median")
    parser.add_argument("--models", nargs="+", default=FRAME_MODELS + SEQUENCE_MODELS)
    parser.add_argument("--profile", action="store_true", help="also profile one bf16 stream update of each model")
    parser.add_argument("--compile", action="store_true", help="also time frame models through the compiled backend")
    parser.add_argument("--accuracy", action="store_true", help="bf16 against fp32 on trained models instead of speed")
    parser.add_argument("--tasks", nargs="+", default=["drawer-close", "window-open"])
    parser.add_argument("--epochs", type=int, default=20)
    parser.add_argument("--out", type=Path, default=Path("runs/bf16-accuracy.json"))
    args = parser.parse_args()
    if args.accuracy:
        rows = accuracy_rows(args.out, args.tasks, args.epochs)
        print(format_table(rows, list(rows[0]), digits=3))
        return
    print(f"{torch.get_num_threads()} threads, {args.frames} frames at the input size")
    rows = speed_rows(args.models, args.image_size, args.frames, args.members, args.compile, args.busy, args.rounds)
    print(format_table(rows, list(rows[0]), digits=2))
    if args.profile:
        for name in args.models:
            print(f"\n{name}: one stream update, operators by their own time\n{profile_stream(name, args.image_size)}")


if __name__ == "__main__":
    main()
