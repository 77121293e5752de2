import torch

from tasksuccess.models import build_network
from tasksuccess.models.domain import DomainAdversarial, DomainHead, reverse_gradient
from tasksuccess.models.fcn import FCN


def test_domain_head_reads_the_flattened_10x10x256_trunk_map():
    assert FCN().feature_size(160) == 25_600 and FCN(width=16).feature_size(160) == 6_400
    head = DomainHead(25_600).eval()
    assert head(torch.zeros(3, 256, 10, 10)).shape == (3, 2)
    widths = [layer.out_features for layer in head if isinstance(layer, torch.nn.Linear)]
    assert widths == [100, 50, 2]


def test_gradient_reversal_is_identity_forward_and_negated_scaled_backward():
    features = torch.ones(4, requires_grad=True)
    output = reverse_gradient(features, 0.5)
    assert torch.equal(output, features)
    (output * torch.arange(4.0)).sum().backward()
    assert torch.allclose(features.grad, -0.5 * torch.arange(4.0))


def test_domain_adversarial_network_predicts_like_its_classifier():
    network = DomainAdversarial(FCN(), 64).eval()
    images = torch.rand(2, 3, 64, 64)
    assert torch.equal(network(images)["logits"], network.classifier(images)["logits"])


def test_registry_builds_every_domain_adaptation_model_for_its_image_size():
    for name in ("dann", "adda", "adda-canonical", "t-fcn-adda"):
        network = build_network(name, 96)
        features = network(torch.rand(2, 3, 96, 96))["features"]
        assert network.domain_head.eval()(features).shape == (2, 2)
    assert "timing" in build_network("t-fcn-adda", 64)(torch.rand(2, 3, 64, 64))


def test_the_domain_head_finds_its_input_size_through_the_network_contract():
    network = build_network("dann", 64, width=16)
    assert network.domain_head[1].in_features == network.feature_size(64) == 64 * 4 * 4
    assert network.domain_head.eval()(network(torch.rand(2, 3, 64, 64))["features"]).shape == (2, 2)
