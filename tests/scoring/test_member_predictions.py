"""The progress of a frame: the timing path's output from the same pass as P(success), in a batch and in a stream."""

import numpy as np
import pytest
import torch
from helpers.classifiers import untrained_classifier
from helpers.demos import square_demo

from tasksuccess.core.errors import ConfigError
from tasksuccess.decision.member_scores import MemberScores, progress_or_success
from tasksuccess.ensemble import ModelEnsemble

FRAME_BACKENDS = ("torch", "onnxruntime", "openvino")  # the backends that run frame models, compiled aside (slow)
TOLERANCE = {"torch": 1e-6, "onnxruntime": 1e-4, "openvino": 1e-4}  # against PyTorch fp32, as tests/inference's


def timing_classifier(members: int = 2, seed: int = 0):
    """Untrained t-fcn networks on the paper trunk, the first member's timing output raised past 1 (at seed 0: about
    1.28 and 0.52), so that the mean is taken before the clipping."""
    torch.manual_seed(seed)
    classifier = untrained_classifier("t-fcn", 64, members=members, precision="fp32", width=4, trunk="paper")
    with torch.no_grad():
        for index, network in enumerate(classifier.networks):
            network.timing_output.bias.add_(1.0 if index == 0 else 0.9)
    return classifier


def frames(count: int = 8):
    return square_demo(0, frames=count).frames


def streamed_progress(stream) -> list[float]:
    """The progress a stream gives after each frame of `frames()`, one at a time."""
    progress = []
    for frame in frames():
        stream.update(frame)
        progress.append(stream.progress)
    assert stream.frames_seen == len(progress)
    return progress


@pytest.mark.parametrize("backend", FRAME_BACKENDS)
def test_the_progress_of_a_stream_is_the_batchs_on_every_backend(backend):
    classifier = timing_classifier()
    expected = classifier.predict_progress(frames())  # PyTorch fp32
    classifier.use_backend(backend)
    batch = classifier.predict_progress(frames())
    np.testing.assert_allclose(batch, expected, atol=TOLERANCE[backend])
    np.testing.assert_allclose(streamed_progress(classifier.stream()), batch, atol=1e-6)  # the same backend


def test_the_progress_is_the_members_mean_timing_clipped_and_comes_with_the_probabilities():
    classifier = timing_classifier()
    logits, timing = classifier.member_outputs(frames())
    assert timing.shape == logits.shape == (2, 8)
    progress = classifier.predict_progress(frames())
    assert (timing[0] > 1.0).all() and progress.dtype == np.float32
    np.testing.assert_allclose(progress, np.clip(timing.mean(axis=0), 0.0, 1.0), atol=1e-6)
    assert not np.allclose(progress, np.clip(timing, 0.0, 1.0).mean(axis=0), atol=1e-2)  # the mean, then the clip
    episode = classifier.predict_episode(frames())
    np.testing.assert_array_equal(episode.progress, progress)
    np.testing.assert_array_equal(episode.probability, classifier.predict_proba(frames()))


def test_a_model_without_a_timing_path_refuses_progress_naming_it():
    classifier = untrained_classifier("fcn", 64, width=4)
    assert not classifier.has_progress and classifier.predict_episode(frames()).progress is None
    message = r"fcn has no timing path, so it gives no progress .*models that have one: t-fcn, t-fcn-adda"
    with pytest.raises(ConfigError, match=message):
        classifier.predict_progress(frames())
    stream = classifier.stream()
    stream.update(frames()[0])
    with pytest.raises(ConfigError, match=message):
        stream.progress


def test_an_ensemble_pools_the_progress_of_every_network_and_refuses_a_classifier_without_one():
    first, second = timing_classifier(seed=1), timing_classifier(members=1, seed=2)
    ensemble = ModelEnsemble([first, second])
    timing = np.concatenate([first.member_outputs(frames())[1], second.member_outputs(frames())[1]])
    np.testing.assert_allclose(ensemble.predict_progress(frames()), np.clip(timing.mean(axis=0), 0, 1), atol=1e-6)
    np.testing.assert_allclose(streamed_progress(ensemble.stream()), ensemble.predict_progress(frames()), atol=1e-6)
    mixed = ModelEnsemble([first, untrained_classifier("fcn", 64, width=4)])
    assert not mixed.has_progress
    with pytest.raises(ConfigError, match="every classifier has a timing path; fcn has none"):
        mixed.predict_progress(frames())


def test_member_scores_clip_pool_and_pick_a_frame():
    scores = MemberScores(np.array([[0.2, 0.9], [0.4, 0.7]]), np.array([[-0.5, 1.5], [0.1, 0.9]]))
    np.testing.assert_allclose(scores.progress, [0.0, 1.0])
    assert scores.frame(1).probabilities.tolist() == [0.9, 0.7] and scores.frame(1).progress == 1.0
    pooled = MemberScores.concatenate([scores, MemberScores(np.array([[0.5, 0.5]]), None)])
    assert pooled.probabilities.shape == (3, 2) and pooled.timing is None and pooled.progress is None
    assert progress_or_success(np.array([0.2, 0.3]), np.array([0.9, 0.1]), 0.5).tolist() == [1.0, 0.3]
