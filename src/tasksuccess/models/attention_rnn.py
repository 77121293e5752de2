"""Attention-RNN: an LSTM encoder over a window of frame embeddings and a Bahdanau-attention LSTM decoder.

The paper's encoder-decoder (REFERENCE.md section 1): an LSTM (500 units) encodes
the window; an LSTM decoder predicts a success probability at every step,
attending (Bahdanau et al.'s additive attention) to the encoder's outputs. As in
attention-based sequence labelling (Liu & Lane 2016), the LSTM decoder's input at
step t is the encoder's output aligned with t, the attention context and the
previous step's label distribution. The paper feeds one-hot true labels there; here
the LSTM decoder reads its own previous prediction, in training as in use, so no
true label is ever an input and a prediction is made the same way in training and
in a live episode. Attention is causal: step t reads steps 1..t only, so every step
is trained on the task the last step is used for. (The LSTM decoder is a layer of
this network, not one of `decision/`'s decoders, which turn a classifier's per-frame
P(success) into the P(success) it returns.)
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from tasksuccess.models.registry import register_model
from tasksuccess.models.sequence import SequenceConfig, SequenceNetwork, build_embedder, causal_mask
from tasksuccess.core.option_fields import option


@dataclass
class AttentionRNNConfig(SequenceConfig):
    hidden: int = option(500, "units of the LSTM encoder and LSTM decoder (the paper: 500)", minimum=1, maximum=4096)
    attention_dim: int = option(128, "width of the additive attention's hidden layer", minimum=1, maximum=4096)


class AdditiveAttention(nn.Module):
    """score(query, key_j) = v . tanh(W_q query + W_k key_j), softmax over the allowed keys."""

    def __init__(self, query_size: int, key_size: int, attention_dim: int) -> None:
        super().__init__()
        self.query = nn.Linear(query_size, attention_dim, bias=False)
        self.key = nn.Linear(key_size, attention_dim)
        self.score = nn.Linear(attention_dim, 1, bias=False)

    def forward(self, query: torch.Tensor, keys: torch.Tensor, projected_keys: torch.Tensor,
                allowed: torch.Tensor) -> torch.Tensor:
        scores = self.score(torch.tanh(projected_keys + self.query(query)[:, None])).squeeze(-1)
        weights = torch.softmax(scores.masked_fill(~allowed, float("-inf")), dim=-1)
        return torch.bmm(weights[:, None], keys).squeeze(1)


class AttentionRNNHead(nn.Module):
    """The LSTM encoder, the additive attention and the LSTM decoder over a window of embeddings."""

    def __init__(self, embedding_size: int, hidden: int, attention_dim: int) -> None:
        super().__init__()
        self.encoder = nn.LSTM(embedding_size, hidden, batch_first=True)
        self.attention = AdditiveAttention(hidden, hidden, attention_dim)
        self.lstm_decoder = nn.LSTMCell(2 * hidden + 2, hidden)
        self.output = nn.Linear(2 * hidden, 2)
        self.register_load_state_dict_pre_hook(_renamed_lstm_decoder_weights)

    def forward(self, embeddings: torch.Tensor, padding: torch.Tensor) -> torch.Tensor:
        encoded, _ = self.encoder(embeddings)
        projected = self.attention.key(encoded)
        allowed = causal_mask(padding)
        batch, steps, hidden = encoded.shape
        state = (encoded.new_zeros(batch, hidden), encoded.new_zeros(batch, hidden))
        previous = encoded.new_zeros(batch, 2)  # the previous step's predicted distribution; none before the first
        step_logits = []
        for step in range(steps):
            context = self.attention(state[0], encoded, projected, allowed[:, step])
            state = self.lstm_decoder(torch.cat([encoded[:, step], context, previous], dim=1), state)
            logits = self.output(torch.cat([state[0], context], dim=1))
            step_logits.append(logits)
            previous = F.softmax(logits.detach(), dim=1).masked_fill(padding[:, step, None], 0.0)
        return torch.stack(step_logits, dim=1)


def _renamed_lstm_decoder_weights(module, state_dict, prefix, *_) -> None:
    """The LSTM decoder's weights saved as `decoder.*` (before it had its name) load as `lstm_decoder.*`, so
    attention-RNNs saved earlier still load."""
    old = prefix + "decoder."
    for key in [key for key in state_dict if key.startswith(old)]:
        state_dict[prefix + "lstm_decoder." + key[len(old):]] = state_dict.pop(key)


@register_model("attention-rnn", config=AttentionRNNConfig, objective="sequence",
                description="frozen FCN embeddings of the last frames -> LSTM encoder -> Bahdanau-attention LSTM decoder")
def build_attention_rnn(config: AttentionRNNConfig) -> SequenceNetwork:
    embedder = build_embedder(config)
    head = AttentionRNNHead(embedder.embedding_size(config.image_size), config.hidden, config.attention_dim)
    return SequenceNetwork(embedder, head, config)
