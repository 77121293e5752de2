"""The early stages of an ImageNet-trained EfficientNet-Lite as the FCN family's trunk (`trunk="efficientnet-lite0"`).

The paper's trunk starts from random weights and learns its filters from five
demos of one look. These stages (stem and blocks up to stride 16, 112 channels
for Lite0) start from ImageNet filters instead, from the weights a package on
the index ships (models/packaged_weights.py), and are trained with the rest of
the network, so the timing path, the domain heads and AdaBN work unchanged: the
map has the paper trunk's stride, and its BatchNorm layers are ordinary ones.

A network is built with random weights; `fit` calls `load_pretrained` on every
trunk of a new network. A saved model holds the trained weights, so loading
needs neither the package nor a download.
"""

from __future__ import annotations

import functools

import torch
from torch import nn

from tasksuccess.models.packaged_weights import PACKAGED_WEIGHTS, map_by_position

PRETRAINED_TRUNKS = tuple(PACKAGED_WEIGHTS)
STRIDE = 16  # the paper trunk's: four 2x2 pools
MAX_FROZEN_STAGES = 4  # the stem and three blocks; Lite0 and Lite2 have five blocks up to stride 16


class PretrainedTrunk(nn.Module):
    """Images in [0, 1] -> the stride-16 map of an EfficientNet-Lite (its own mean and std inside).

    `frozen_stages` of its first stages (the stem, then blocks) keep their ImageNet weights: no gradient flows
    through them, which made a training step of `t-fcn` at 96 px 1.42x faster with the stem and two blocks frozen
    (their maps are the largest). Their BatchNorm statistics still follow the frames, so AdaBN is unchanged.
    """

    def __init__(self, name: str, frozen_stages: int = 0) -> None:
        super().__init__()
        import timm

        self.name = name
        self.source = PACKAGED_WEIGHTS[name]
        model = timm.create_model(self.source.backbone, pretrained=False, num_classes=0)
        last = next(info for info in model.feature_info if info["reduction"] == STRIDE)  # e.g. "blocks.4"
        self.stem = nn.Sequential(model.conv_stem, model.bn1)
        self.blocks = model.blocks[: int(last["module"].split(".")[1]) + 1]
        self.out_channels = int(last["num_chs"])
        for stage in [self.stem, *self.blocks][:frozen_stages]:
            stage.requires_grad_(False)
        data = timm.data.resolve_model_data_config(model)
        self.register_buffer("mean", torch.tensor(data["mean"]).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(data["std"]).view(1, 3, 1, 1), persistent=False)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return self.blocks(self.stem((images - self.mean) / self.std))

    def feature_size(self, image_size: int) -> int:
        side = -(-image_size // STRIDE)  # TF "same" padding rounds up
        return self.out_channels * side * side

    def load_pretrained(self) -> dict:
        """Copy the packaged ImageNet weights of these stages in; returns where they came from (for model.json)."""
        stem, blocks, record = _imagenet_stages(self.name, len(self.blocks))
        self.stem.load_state_dict(stem)
        self.blocks.load_state_dict(blocks)
        return dict(record)


@functools.lru_cache(maxsize=None)
def _imagenet_stages(name: str, blocks: int) -> tuple[dict, dict, dict]:
    """The packaged ImageNet weights of the stem and the first `blocks` blocks, and their record: the file is read,
    mapped and hashed once per process, not once per fold network."""
    import timm

    from tasksuccess.models.backbone import file_sha256, read_state_dict

    source = PACKAGED_WEIGHTS[name]
    path = source.path()
    full = timm.create_model(source.backbone, pretrained=False)
    full.load_state_dict(map_by_position(read_state_dict(path), full.state_dict(), str(path)))
    record = {"source": "package", "name": name, "package": source.package, "version": source.version(),
              "sha256": file_sha256(path), "pretrained": True}
    return nn.Sequential(full.conv_stem, full.bn1).state_dict(), full.blocks[:blocks].state_dict(), record


def load_pretrained_trunks(network: nn.Module) -> dict | None:
    """Give every pretrained trunk in a new network its ImageNet weights; the record of the first, or None."""
    records = [module.load_pretrained() for module in network.modules() if isinstance(module, PretrainedTrunk)]
    return records[0] if records else None
