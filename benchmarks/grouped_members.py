"""Would the ensemble's members run faster as one grouped network? Issue 25, part 3, measured before building it.

Three untrained members (pooled-first inference copies, as the exports run them) of the
default `t-fcn` (EfficientNet-Lite0 trunk) and of `t-fcn-adda` (the paper's trunk) at
160x160 and fp32, run member by member against as one network: their weights stacked
(`torch.func.stack_module_state`) and run under `torch.vmap`, which turns every conv of
the three into one grouped conv. In eager PyTorch and in OpenVINO (both graphs through
`torch.export` and `openvino.convert_model`, so that only the grouping differs).
Images per second (ensemble decisions) at batch 1 and 32, the median of `--rounds`
rounds that visit every variant in turn, and the largest difference between the two
ways' logits.

    TASKSUCCESS_CACHE=/tmp/cache .venv/bin/python benchmarks/grouped_members.py > benchmarks/grouped-members-sixth.txt
"""

from __future__ import annotations

import argparse
import copy

import numpy as np
import torch
from rewrite_speed import rate
from torch.func import functional_call, stack_module_state

from tasksuccess.evaluation.text_tables import format_table
from tasksuccess.inference.openvino_backend import import_openvino
from tasksuccess.inference.rewrites import inference_copy
from tasksuccess.models import model_spec

openvino = import_openvino()  # telemetry off, as the library imports it

BATCHES = (1, 32)


class OneByOne(torch.nn.Module):
    def __init__(self, members: list[torch.nn.Module]) -> None:
        super().__init__()
        self.members = torch.nn.ModuleList(members)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return torch.stack([member(images)["logits"] for member in self.members])


class Grouped(torch.nn.Module):
    """The members' weights stacked along a new first dimension, one vmapped call for all."""

    def __init__(self, members: list[torch.nn.Module]) -> None:
        super().__init__()
        parameters, self.buffers_ = stack_module_state(members)
        self.parameters_ = {name: value.detach() for name, value in parameters.items()}
        self.skeleton = [copy.deepcopy(members[0]).to("meta")]  # a list: not a submodule, holds no weights

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        def member(parameters, buffers, images):
            return functional_call(self.skeleton[0], (parameters, buffers), (images,))["logits"]

        return torch.vmap(member, in_dims=(0, 0, None))(self.parameters_, self.buffers_, images)


def members_of(model: str, count: int) -> list[torch.nn.Module]:
    spec = model_spec(model)
    config = spec.make_config(image_size=160)
    members = [inference_copy(spec.build(config)) for _ in range(count)]
    for module in (module for member in members for module in member.modules()):
        if hasattr(module, "inplace"):
            module.inplace = False  # vmap and torch.export refuse in-place activations
    return members


def openvino_runner(module: torch.nn.Module, batches: tuple[int, ...], image_size: int = 160):
    """One compiled model per batch size (torch.export fixes the batch of the grouped graph)."""
    core, requests = openvino.Core(), {}
    for batch in batches:
        with torch.no_grad():
            model = openvino.convert_model(torch.export.export(module, (torch.rand(batch, 3, image_size, image_size),)))
        compiled = core.compile_model(model, "CPU", {"PERFORMANCE_HINT": "LATENCY", "INFERENCE_PRECISION_HINT": "f32"})
        requests[batch] = compiled.create_infer_request()
    return lambda images: requests[len(images)].infer({0: images.numpy()})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--frames", type=int, default=64)
    parser.add_argument("--members", type=int, default=3)
    args = parser.parse_args()
    torch.manual_seed(0)
    images = torch.rand(args.frames, 3, 160, 160)
    variants, differences = {}, {}
    for model in ("t-fcn", "t-fcn-adda"):
        members = members_of(model, args.members)
        one_by_one, grouped = OneByOne(members).eval(), Grouped(members)
        with torch.inference_mode():
            differences[model] = float((one_by_one(images[:4]) - grouped(images[:4])).abs().max())
        variants[(model, "torch", "one by one")] = one_by_one
        variants[(model, "torch", "grouped")] = grouped
        variants[(model, "openvino", "one by one")] = openvino_runner(one_by_one, BATCHES)
        variants[(model, "openvino", "grouped")] = openvino_runner(grouped, BATCHES)
    rates: dict[tuple, list[float]] = {}
    with torch.inference_mode():
        for _ in range(args.rounds):
            for key, run in variants.items():
                for batch in BATCHES:
                    rates.setdefault((*key, batch), []).append(rate(run, images, batch))
    rows = []
    for (model, backend, way, batch), measured in rates.items():
        baseline = np.median(rates[(model, backend, "one by one", batch)])
        rows.append({"model": model, "backend": backend, "members run": way, "batch": batch,
                     "images / s": float(np.median(measured)), "vs one by one": float(np.median(measured) / baseline)})
    print(f"{torch.get_num_threads()} threads, {args.members} members at 160x160, fp32, median of {args.rounds} rounds")
    print(format_table(rows, list(rows[0]), digits=2))
    for model, difference in differences.items():
        print(f"{model}: largest |grouped - one by one| logit difference {difference:.2e}")


if __name__ == "__main__":
    main()
