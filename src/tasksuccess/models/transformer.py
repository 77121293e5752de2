"""Transformer: causal self-attention over a window of frame embeddings, a prediction per step.

Defaults near the paper's public code (model width 200, 3 layers, 4 heads,
feed-forward 100, dropout 0.05), without its two defects (REFERENCE.md section 2):
the prediction scored against a frame's label is the prediction for that frame
(step t of the window is frame t; causal masking lets it read only frames up to
t), and every layer built is on the path to the output (no encoder whose output
is dropped). Pre-norm blocks, sinusoidal positions over the window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from tasksuccess.core.errors import ConfigError
from tasksuccess.models.registry import register_model
from tasksuccess.models.sequence import MAX_WINDOW, SequenceConfig, SequenceNetwork, build_embedder, causal_mask
from tasksuccess.core.option_fields import option


@dataclass
class TransformerConfig(SequenceConfig):
    model_dim: int = option(200, "width of the attention layers (the paper: 200)", minimum=2, maximum=4096)
    layers: int = option(3, "self-attention blocks (the paper: 3)", minimum=1, maximum=48)
    heads: int = option(4, "attention heads; model_dim must divide by it (the paper: 4)", minimum=1, maximum=64)
    feedforward: int = option(100, "hidden width of each block's feed-forward layer (the paper: 100)",
                              minimum=1, maximum=16384)
    dropout: float = option(0.05, "dropout in attention and feed-forward layers (the paper: 0.05)", minimum=0, below=1)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.model_dim % self.heads:
            raise ConfigError(f"invalid model option model_dim={self.model_dim}; it must divide by heads={self.heads}")


def sinusoidal_positions(steps: int, width: int) -> torch.Tensor:
    """Vaswani et al.'s fixed position encodings, steps x width."""
    position = torch.arange(steps, dtype=torch.float32)[:, None]
    frequency = torch.exp(torch.arange(0, width, 2, dtype=torch.float32) * (-math.log(10000.0) / width))
    encoding = torch.zeros(steps, width)
    encoding[:, 0::2] = torch.sin(position * frequency)
    encoding[:, 1::2] = torch.cos(position * frequency[: width // 2])
    return encoding


class SelfAttentionBlock(nn.Module):
    def __init__(self, width: int, heads: int, feedforward: int, dropout: float) -> None:
        super().__init__()
        self.heads, self.dropout = heads, dropout
        self.attention_norm = nn.LayerNorm(width)
        self.query_key_value = nn.Linear(width, 3 * width)
        self.attention_output = nn.Linear(width, width)
        self.feedforward_norm = nn.LayerNorm(width)
        self.feedforward = nn.Sequential(nn.Linear(width, feedforward), nn.ReLU(), nn.Dropout(dropout),
                                         nn.Linear(feedforward, width))
        self.residual_dropout = nn.Dropout(dropout)

    def forward(self, steps: torch.Tensor, allowed: torch.Tensor) -> torch.Tensor:
        batch, length, width = steps.shape
        query, key, value = (part.reshape(batch, length, self.heads, width // self.heads).transpose(1, 2)
                             for part in self.query_key_value(self.attention_norm(steps)).chunk(3, dim=-1))
        attended = F.scaled_dot_product_attention(query, key, value, attn_mask=allowed[:, None],
                                                  dropout_p=self.dropout if self.training else 0.0)
        attended = attended.transpose(1, 2).reshape(batch, length, width)
        steps = steps + self.residual_dropout(self.attention_output(attended))
        return steps + self.residual_dropout(self.feedforward(self.feedforward_norm(steps)))


class CausalTransformerHead(nn.Module):
    def __init__(self, embedding_size: int, config: TransformerConfig) -> None:
        super().__init__()
        self.input = nn.Linear(embedding_size, config.model_dim)
        self.register_buffer("positions", sinusoidal_positions(MAX_WINDOW, config.model_dim), persistent=False)
        self.input_dropout = nn.Dropout(config.dropout)
        self.blocks = nn.ModuleList(SelfAttentionBlock(config.model_dim, config.heads, config.feedforward, config.dropout)
                                    for _ in range(config.layers))
        self.output_norm = nn.LayerNorm(config.model_dim)
        self.output = nn.Linear(config.model_dim, 2)

    def forward(self, embeddings: torch.Tensor, padding: torch.Tensor) -> torch.Tensor:
        steps = self.input_dropout(self.input(embeddings) + self.positions[: embeddings.shape[1]])
        allowed = causal_mask(padding)
        for block in self.blocks:
            steps = block(steps, allowed)
        return self.output(self.output_norm(steps))


@register_model("transformer", config=TransformerConfig, objective="sequence",
                description="frozen FCN embeddings of the last frames -> causal self-attention, a prediction per step")
def build_transformer(config: TransformerConfig) -> SequenceNetwork:
    embedder = build_embedder(config)
    return SequenceNetwork(embedder, CausalTransformerHead(embedder.embedding_size(config.image_size), config), config)
