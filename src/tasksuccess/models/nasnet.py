"""The paper's NASNet baseline: frozen ImageNet features and a feed-forward head.

NASNet-A Large (timm's `nasnetalarge`, 331x331, inputs scaled to [-1, 1] by its
own data config) gives 4032 global-average-pooled features per frame; the head is
the paper's Dense 2048 -> 512 -> Dropout 0.2 -> 128 -> 32 -> 8 -> 1 with ReLU
between (REFERENCE.md section 1). `backbone` swaps in any timm model for the same
frozen-features-and-head path (`--backbone resnet18`).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from tasksuccess.models.backbone import BackboneConfig, FeatureNetwork, single_logit
from tasksuccess.models.registry import register_model
from tasksuccess.core.option_fields import option

HEAD_WIDTHS = (2048, 512, 128, 32, 8)
DROPOUT_AFTER = 512  # the paper's single dropout layer follows the 512-unit layer


@dataclass
class NASNetConfig(BackboneConfig):
    backbone: str = option("nasnetalarge", "timm model name of the pretrained feature extractor (the paper: "
                                           "nasnetalarge)")
    dropout: float = option(0.2, "dropout after the head's 512-unit layer", minimum=0, below=1)


class FeatureHeadNetwork(FeatureNetwork):
    """Pooled backbone features -> the paper's dense head -> one success logit."""

    def __init__(self, config: NASNetConfig) -> None:
        super().__init__(config)
        layers, previous = [], self.backbone.num_features
        for width in HEAD_WIDTHS:
            layers += [nn.Linear(previous, width), nn.ReLU(inplace=True)]
            if width == DROPOUT_AFTER:
                layers.append(nn.Dropout(config.dropout))
            previous = width
        layers.append(nn.Linear(previous, 1))
        self.head = nn.Sequential(*layers)

    def features(self, images: torch.Tensor) -> torch.Tensor:
        return self.backbone.pooled(images)

    def classify(self, features: torch.Tensor) -> dict[str, torch.Tensor]:
        return {"logits": single_logit(self.head(features.float())), "features": features}


@register_model("nasnet", config=NASNetConfig, objective="backbone",
                description="the paper's baseline: frozen pretrained NASNet-A Large (or --backbone) + dense head")
def build_nasnet(config: NASNetConfig) -> FeatureHeadNetwork:
    return FeatureHeadNetwork(config)
