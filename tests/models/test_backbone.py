import hashlib

import numpy as np
import pytest
import timm
import torch
from safetensors.torch import save_file

from tasksuccess.core.errors import ConfigError
from tasksuccess.models import build_network, model_spec
from tasksuccess.models.backbone import Backbone, pretrained_backbone

SMALL = "resnet10t"




def timm_weights(tmp_path, suffix: str, seed: int = 7):
    """A timm resnet10t state dict with its classifier, as timm saves one, and the model it came from."""
    torch.manual_seed(seed)
    reference = timm.create_model(SMALL, pretrained=False).eval()
    path = tmp_path / f"resnet10t{suffix}"
    state = {key: value.contiguous() for key, value in reference.state_dict().items()}
    if suffix == ".safetensors":
        save_file(state, str(path))
    else:
        torch.save({"state_dict": state, "epoch": 3}, path)
    return path, reference


@pytest.mark.parametrize("suffix", [".safetensors", ".pth"])
def test_a_weights_file_gives_the_backbone_its_features_exactly(tmp_path, offline, suffix):
    path, reference = timm_weights(tmp_path, suffix)
    config = model_spec("nasnet").make_config(backbone=SMALL, image_size=64, backbone_weights=str(path))
    backbone, record = pretrained_backbone(config)
    images = torch.rand(3, 3, 64, 64)
    mean, std = torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1), torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)
    with torch.no_grad():
        expected = reference.forward_features((images - mean) / std)
        assert torch.equal(backbone.eval().feature_map(images), expected)
    assert record == {"source": "file", "path": str(path.resolve()), "pretrained": True,
                      "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}


def test_without_weights_the_error_says_how_to_give_them(offline):
    config = model_spec("nasnet").make_config(backbone=SMALL, image_size=64)
    with pytest.raises(ConfigError, match="--backbone-weights PATH.*--random-init"):
        pretrained_backbone(config)


def test_random_init_is_recorded_as_not_pretrained(offline):
    config = model_spec("spatial-mlp").make_config(image_size=64, random_init=True)
    _, record = pretrained_backbone(config)
    assert record == {"source": "random", "pretrained": False}


def test_weights_of_another_model_or_a_broken_file_are_refused_naming_the_file(tmp_path, offline):
    torch.manual_seed(0)
    other = tmp_path / "resnet18.safetensors"
    save_file(timm.create_model("resnet18", pretrained=False).state_dict(), str(other))
    broken = tmp_path / "broken.pth"
    broken.write_bytes(b"not a checkpoint")
    for path in (other, broken, tmp_path / "missing.safetensors"):
        config = model_spec("nasnet").make_config(backbone=SMALL, image_size=64, backbone_weights=str(path))
        with pytest.raises(ConfigError, match=path.name):
            pretrained_backbone(config)


def test_feature_shapes_follow_each_model():
    nasnet = build_network("nasnet", image_size=96)
    spatial = build_network("spatial-mlp", config=model_spec("spatial-mlp").make_config(image_size=64, cameras="front,wrist"))
    with torch.no_grad():
        assert nasnet.eval().features(torch.rand(2, 3, 96, 96)).shape == (2, 4032)  # NASNet-A Large's pooled features
        views = torch.rand(2, 2, 3, 64, 64)
        assert spatial.eval().features(views).shape == (2, 2, 512, 4, 4)  # per camera, pooled to the 4x4 grid
        assert spatial(views)["logits"].shape == (2, 2)
        with pytest.raises(ConfigError, match="reads 2 camera views"):
            spatial.features(torch.rand(2, 3, 64, 64))


def test_the_input_size_and_normalisation_are_the_backbones_own():
    assert model_spec("nasnet").make_config().image_size == 331
    assert model_spec("nasnet").make_config(backbone="resnet18").image_size == 224
    assert model_spec("spatial-mlp").make_config().image_size == 176
    nasnet = Backbone("nasnetalarge")
    assert nasnet.mean.flatten().tolist() == [0.5] * 3 and nasnet.std.flatten().tolist() == [0.5] * 3  # [-1, 1]
    with pytest.raises(ConfigError, match="not a timm model"):
        model_spec("nasnet").make_config(backbone="no-such-net")


def test_last_stage_finetuning_trains_only_the_last_stage_and_freezes_the_rest():
    network = build_network("nasnet", config=model_spec("nasnet").make_config(backbone=SMALL, image_size=64,
                                                                             finetune="last-stage"))
    trainable = {name for name, parameter in network.backbone.model.named_parameters() if parameter.requires_grad}
    assert trainable and all(name.startswith("layer4.") for name in trainable)
    network.train()
    assert network.backbone.model.layer4[0].bn1.training and not network.backbone.model.layer1[0].bn1.training
    groups = network.parameter_groups(1e-3)
    assert [group["lr"] for group in groups] == [1e-3, pytest.approx(1e-4)]
    frozen = build_network("nasnet", config=model_spec("nasnet").make_config(backbone=SMALL, image_size=64))
    assert not any(parameter.requires_grad for parameter in frozen.backbone.parameters())
    assert np.isclose(sum(p.numel() for p in frozen.parameter_groups(1e-3)[0]["params"]),
                      sum(p.numel() for p in frozen.head.parameters()))
