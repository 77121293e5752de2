import json

import numpy as np
import pytest
import timm
import torch
from helpers.demos import square_demo
from safetensors import safe_open
from safetensors.torch import save_file

from tasksuccess.classifier import load
from tasksuccess.persistence.model_folder import WEIGHTS_FILE
from tasksuccess.demos.demo import Demo
from tasksuccess.core.errors import DataError
from tasksuccess.training import fit

SMALL = dict(backbone="resnet10t", image_size=64, epochs=2, progress=False)
ONE_NETWORK = dict(validation="holdout")




@pytest.fixture
def weights_file(tmp_path):
    torch.manual_seed(11)
    state = timm.create_model("resnet10t", pretrained=False).state_dict()
    path = tmp_path / "resnet10t.safetensors"
    save_file({key: value.contiguous() for key, value in state.items()}, str(path))
    return path, state


def count_backbone_images(network) -> list[int]:
    seen = [0]
    network.backbone.model.conv1.register_forward_hook(lambda module, inputs, output: seen.__setitem__(0, seen[0] + len(inputs[0])))
    return seen


def test_a_frozen_backbone_is_shared_unchanged_computed_once_and_saved_once(tmp_path, offline, square_demos, weights_file):
    path, state = weights_file
    classifier = fit("nasnet", square_demos, backbone_weights=str(path), folds=3, **SMALL)
    backbones = {id(network.backbone) for network in classifier.networks}
    assert len(classifier.networks) == 3 and len(backbones) == 1
    after = classifier.network.backbone.model.state_dict()
    assert all(torch.equal(after[key], value) for key, value in state.items() if key in after)  # training left it alone
    record = classifier.training.backbone.weights
    assert record["source"] == "file" and record["sha256"] and "sha256:" in classifier.display_name

    classifier.save(tmp_path / "model")
    with safe_open(str(tmp_path / "model" / WEIGHTS_FILE), framework="pt") as file:
        keys = list(file.keys())
    assert any(key.startswith("members.0.backbone.") for key in keys)
    assert not any(key.startswith(("members.1.backbone.", "members.2.backbone.")) for key in keys)
    loaded = load(tmp_path / "model", backend="torch")  # offline: the weights come from the saved file alone
    assert len({id(network.backbone) for network in loaded.networks}) == 1
    frames = square_demos[0].frames
    np.testing.assert_allclose(loaded.predict_proba(frames), classifier.predict_proba(frames), atol=1e-6)

    seen = count_backbone_images(loaded.network)
    loaded.member_logits(frames)
    assert seen[0] == len(frames)  # three members, one backbone pass


def test_training_computes_each_frames_features_once_and_the_disk_cache_serves_a_second_run(tmp_path, offline, square_demos,
                                                                                            monkeypatch):
    from tasksuccess.training import backbone_features

    computed = []
    original = backbone_features.backbone_features

    def counting(network, images, *args, **kwargs):
        computed.append(len(images))
        return original(network, images, *args, **kwargs)

    monkeypatch.setattr("tasksuccess.training.loop.backbone_features", counting)
    frames = sum(len(demo) for demo in square_demos)
    first = fit("nasnet", square_demos, random_init=True, feature_cache=str(tmp_path / "cache"), folds=2, **SMALL)
    assert computed == [frames]  # every fold and epoch reads the same features
    assert first.training.backbone["feature_cache"] | {"folder": None} == {"folder": None, "hits": 0, "computed": frames}
    second = fit("nasnet", square_demos, random_init=True, feature_cache=str(tmp_path / "cache"), folds=2, **SMALL)
    assert second.training.backbone["feature_cache"]["hits"] == frames
    assert second.training.backbone["feature_cache"]["computed"] == 0
    np.testing.assert_array_equal(second.predict_proba(square_demos[0].frames), first.predict_proba(square_demos[0].frames))
    other_seed = fit("nasnet", square_demos, random_init=True, feature_cache=str(tmp_path / "cache"), **ONE_NETWORK,
                     **SMALL, seed=1)
    assert other_seed.training.backbone["feature_cache"]["hits"] == 0  # other random weights, other features


def test_spatial_mlp_reads_two_camera_views(offline):
    def two_views(index: int) -> Demo:
        main = square_demo(index, seed=0)
        wrist = square_demo(index, seed=1, size=48)
        wrist.frames[:, :, :8] = 0  # a second camera sees the scene otherwise
        return Demo(main.frames, main.success, name=main.name, views={"wrist": wrist.frames})

    demos = [two_views(index) for index in range(4)]
    classifier = fit("spatial-mlp", demos, random_init=True, image_size=64, epochs=2, progress=False, **ONE_NETWORK)
    assert classifier.model_config.cameras == "main,wrist"
    assert len(classifier.network.camera_heads) == 2
    probabilities = classifier.predict_proba(demos[0])
    stream = classifier.stream()
    streamed = [stream.update({"main": demos[0].frames[t], "wrist": demos[0].views["wrist"][t]})
                for t in range(len(demos[0]))]
    np.testing.assert_allclose(streamed, probabilities, atol=1e-6)
    with pytest.raises(DataError, match="reads 2 cameras"):
        classifier.predict_proba(demos[0].frames)
    with pytest.raises(DataError, match="no camera 'wrist'"):
        classifier.predict_proba(square_demo(9))


def test_spatial_mlp_trains_with_lerobots_optimiser_unless_told_otherwise(offline, square_demos):
    config = fit("spatial-mlp", square_demos, random_init=True, image_size=64, epochs=1, progress=False,
                 **ONE_NETWORK).training.config
    assert (config["optimizer"], config["learning_rate"], config["weight_decay"], config["gradient_clip"]) == \
        ("adamw", 1e-4, 0.01, 1.0)
    told = fit("spatial-mlp", square_demos, random_init=True, image_size=64, epochs=1, progress=False, learning_rate=1e-3,
               **ONE_NETWORK)
    assert told.training.config["learning_rate"] == 1e-3 and told.training.config["optimizer"] == "adamw"
    assert fit("nasnet", square_demos, random_init=True, **SMALL, **ONE_NETWORK).training.config["optimizer"] == "adam"


def test_last_stage_finetuning_changes_only_the_last_stage(offline, square_demos, weights_file):
    path, state = weights_file
    classifier = fit("nasnet", square_demos[:3], backbone_weights=str(path), finetune="last-stage", **ONE_NETWORK,
                     **{**SMALL, "epochs": 1})
    after = classifier.network.backbone.model.state_dict()
    changed = {key for key, value in state.items() if key in after and not torch.equal(after[key], value)}
    assert changed and all(key.startswith("layer4.") for key in changed)
    saved = json.loads(json.dumps(classifier.training["backbone"]))
    assert saved["finetune"] == "last-stage" and "feature_cache" not in saved
