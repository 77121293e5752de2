"""The LeRobot / HIL-SERL reward classifier: a frozen backbone per camera view, spatial learned embeddings, an MLP.

Per camera: the backbone's last feature map (pooled to a 4x4 grid), spatial
learned embeddings (8 learned kernels over the grid per channel, as HIL-SERL's
SpatialLearnedEmbeddings), dropout -> Linear -> LayerNorm -> Tanh. The cameras'
vectors are concatenated, then Linear(256) -> dropout -> LayerNorm -> ReLU ->
Linear(1) (REFERENCE.md section 5). One backbone serves every camera. Trained with
their defaults: AdamW at 1e-4, weight decay 0.01, gradient clipping at 1.0.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from tasksuccess.core.errors import ConfigError
from tasksuccess.models.backbone import BackboneConfig, FeatureNetwork, single_logit
from tasksuccess.models.cameras import ALL_CAMERAS, camera_list, resolve_all_cameras
from tasksuccess.models.registry import register_model
from tasksuccess.core.option_fields import option


@dataclass
class SpatialMLPConfig(BackboneConfig):
    backbone: str = option("resnet10t", "timm model name of the pretrained feature extractor (LeRobot: resnet10)")
    cameras: str = option(ALL_CAMERAS, "camera views to read, comma-separated, in order ('all': every view of the "
                                       "training demos)")
    spatial_grid: int = option(4, "the feature map is pooled to this grid before the spatial embeddings", minimum=1,
                               maximum=16)
    spatial_features: int = option(8, "learned spatial kernels per channel", minimum=1, maximum=64)
    latent_dim: int = option(256, "width of each camera's embedding", minimum=8, maximum=4096)
    hidden_dim: int = option(256, "width of the MLP's hidden layer", minimum=8, maximum=4096)
    dropout: float = option(0.1, "dropout before each camera's Linear and in the MLP", minimum=0, below=1)

    def camera_names(self) -> list[str] | None:
        return camera_list(self.cameras)

    def resolve_cameras(self, demos) -> None:
        self.cameras = resolve_all_cameras(self.cameras, demos)


class SpatialLearnedEmbeddings(nn.Module):
    """Each channel's map weighted by `features` learned kernels and summed over the grid: B x C x G x G -> B x C*K."""

    def __init__(self, channels: int, grid: int, features: int) -> None:
        super().__init__()
        self.kernel = nn.Parameter(torch.randn(channels, grid, grid, features) / grid)

    def forward(self, feature_map: torch.Tensor) -> torch.Tensor:
        return torch.einsum("bchw,chwk->bck", feature_map, self.kernel).flatten(1)


class SpatialMLP(FeatureNetwork):
    def __init__(self, config: SpatialMLPConfig) -> None:
        super().__init__(config)
        cameras = config.camera_names()
        if cameras is None:
            raise ConfigError("spatial-mlp needs its camera names (cameras='all' is resolved from the training demos)")
        with torch.no_grad():
            probe = self.backbone.eval().feature_map(torch.zeros(1, 3, config.image_size, config.image_size))
        if probe.ndim != 4:
            raise ConfigError(f"spatial-mlp needs a convolutional backbone (a B x C x H x W feature map); "
                              f"{config.backbone} gives {tuple(probe.shape)}")
        channels, grid = probe.shape[1], config.spatial_grid
        self.cameras = cameras
        self.grid = grid
        self.camera_heads = nn.ModuleList(
            nn.Sequential(SpatialLearnedEmbeddings(channels, grid, config.spatial_features), nn.Dropout(config.dropout),
                          nn.Linear(channels * config.spatial_features, config.latent_dim),
                          nn.LayerNorm(config.latent_dim), nn.Tanh())
            for _ in cameras)
        self.head = nn.Sequential(nn.Linear(config.latent_dim * len(cameras), config.hidden_dim), nn.Dropout(config.dropout),
                                  nn.LayerNorm(config.hidden_dim), nn.ReLU(), nn.Linear(config.hidden_dim, 1))

    def features(self, images: torch.Tensor) -> torch.Tensor:
        """B x V x 3 x S x S (or B x 3 x S x S for one camera) -> B x V x C x G x G, one backbone for every view."""
        views = images if images.ndim == 5 else images.unsqueeze(1)
        if views.shape[1] != len(self.cameras):
            raise ConfigError(f"spatial-mlp reads {len(self.cameras)} camera views ({', '.join(self.cameras)}), "
                              f"got {views.shape[1]}")
        feature_map = F.adaptive_avg_pool2d(self.backbone.feature_map(views.flatten(0, 1)), self.grid)
        return feature_map.unflatten(0, views.shape[:2])

    def classify(self, features: torch.Tensor) -> dict[str, torch.Tensor]:
        per_camera = [head(features[:, index].float()) for index, head in enumerate(self.camera_heads)]
        return {"logits": single_logit(self.head(torch.cat(per_camera, dim=1))), "features": features}


@register_model("spatial-mlp", config=SpatialMLPConfig, objective="backbone",
                training_defaults={"optimizer": "adamw", "learning_rate": 1e-4, "weight_decay": 0.01, "gradient_clip": 1.0},
                description="LeRobot / HIL-SERL reward classifier: frozen resnet10t per camera, spatial embeddings, MLP")
def build_spatial_mlp(config: SpatialMLPConfig) -> SpatialMLP:
    return SpatialMLP(config)
