"""Windows of frames and the two sequence networks: what a prediction may read."""

import pytest
import torch

from tasksuccess.models import build_network, model_names, model_spec
from tasksuccess.models.sequence import causal_mask, gather_windows, window_indices

SEQUENCE_MODELS = [name for name in model_names() if model_spec(name).reads == "window"]


def demo_layout(*lengths: int) -> torch.Tensor:
    """frame_index of demos laid end to end, as FrameSet keeps them."""
    return torch.cat([torch.arange(length) for length in lengths])


def test_the_sequence_models_are_registered_as_window_readers():
    assert {"attention-rnn", "transformer"} <= set(SEQUENCE_MODELS)


def test_a_window_at_a_demo_start_is_zero_padded_and_ends_at_the_current_frame():
    frame_index = demo_layout(5)
    indices, padding = window_indices(torch.arange(5), frame_index, window=3)
    assert indices.tolist() == [[0, 0, 0], [0, 0, 1], [0, 1, 2], [1, 2, 3], [2, 3, 4]]
    assert padding.tolist() == [[True, True, False], [True, False, False]] + [[False, False, False]] * 3
    embeddings = torch.arange(1.0, 6.0)[:, None]
    windows = gather_windows(embeddings, indices, padding)
    assert windows[0].flatten().tolist() == [0.0, 0.0, 1.0]  # padded steps are zeros
    assert windows[4].flatten().tolist() == [3.0, 4.0, 5.0]


def test_no_window_holds_a_frame_of_another_demo():
    lengths = (4, 2, 7, 1, 3)
    frame_index = demo_layout(*lengths)
    demo_of_frame = torch.cat([torch.full((length,), demo) for demo, length in enumerate(lengths)])
    ends = torch.arange(len(frame_index))
    indices, padding = window_indices(ends, frame_index, window=5)
    same_demo = demo_of_frame[indices] == demo_of_frame[ends][:, None]
    assert bool((same_demo | padding).all())
    # every frame of the demo up to the end is in its window, and nothing after it
    for end in ends.tolist():
        real = indices[end][~padding[end]]
        assert real.tolist() == list(range(end - min(int(frame_index[end]), 4), end + 1))


def test_the_attention_mask_is_causal_and_skips_padding_for_real_steps():
    padding = torch.tensor([[True, False, False]])
    allowed = causal_mask(padding)[0]
    assert allowed.tolist() == [[True, False, False], [False, True, False], [False, True, True]]


@pytest.mark.parametrize("name", SEQUENCE_MODELS)
def test_a_step_reads_only_itself_and_the_steps_before_it(name):
    torch.manual_seed(0)
    network = build_network(name, 64).eval()
    embeddings = torch.randn(2, 10, network.embedding_size)
    padding = torch.zeros(2, 10, dtype=torch.bool)
    padding[1, :4] = True
    embeddings[1, :4] = 0
    changed = embeddings.clone()
    changed[:, 6:] = torch.randn(2, 4, network.embedding_size)
    with torch.no_grad():
        outputs = network(embeddings, padding)
        before, after = outputs["step_logits"], network(changed, padding)["step_logits"]
    torch.testing.assert_close(before[:, :6], after[:, :6], rtol=0, atol=1e-6)
    assert not torch.allclose(before[:, 6:], after[:, 6:])
    assert torch.equal(outputs["logits"], before[:, -1])


@pytest.mark.parametrize("name", SEQUENCE_MODELS)
def test_every_layer_of_a_sequence_head_is_on_the_path_to_the_output(name):
    torch.manual_seed(0)
    network = build_network(name, 64)
    embeddings = torch.randn(3, 10, network.embedding_size)
    network(embeddings, torch.zeros(3, 10, dtype=torch.bool))["logits"].sum().backward()
    unused = [key for key, parameter in network.head.named_parameters() if parameter.grad is None or not parameter.grad.any()]
    assert not unused


def test_the_embedding_size_is_what_the_embedder_gives():
    for embedder in ("fcn", "t-fcn"):
        for size in (64, 96, 160):
            network = build_network("transformer", size, embedder_model=embedder, width=8).eval()
            assert network.embed(torch.rand(2, 3, size, size)).shape == (2, network.embedding_size)


def test_transformer_options_shape_the_network():
    deeper = build_network("transformer", 64, layers=5, model_dim=64, heads=8)
    assert len(deeper.head.blocks) == 5 and deeper.head.output.in_features == 64
    with pytest.raises(Exception, match="model_dim=30; it must divide by heads=4"):
        build_network("transformer", 64, model_dim=30)
