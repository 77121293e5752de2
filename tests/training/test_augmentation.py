import pytest
import torch

from tasksuccess.training.augmentation import STRENGTHS, augment, random_convolution
from tasksuccess.training.config import AUGMENTATIONS


def images(count: int = 6) -> torch.Tensor:
    return torch.rand(count, 3, 32, 32, generator=torch.Generator().manual_seed(3))


def test_every_augmentation_is_registered_and_offered():
    assert set(AUGMENTATIONS) == {"off", *STRENGTHS}


@pytest.mark.parametrize("strength", list(STRENGTHS))
def test_each_augmentation_is_seeded_in_range_and_per_image(strength):
    first = augment(images(), torch.Generator().manual_seed(0), strength)
    again = augment(images(), torch.Generator().manual_seed(0), strength)
    other = augment(images(), torch.Generator().manual_seed(1), strength)
    assert first.shape == images().shape and first.min() >= 0 and first.max() <= 1
    assert torch.equal(first, again) and not torch.equal(first, other)


def test_random_convolution_changes_texture_and_keeps_each_channels_mean():
    original = images()
    chosen = torch.tensor([1.0, 0.0] * 3).view(6, 1, 1, 1)
    changed = random_convolution(original, chosen, torch.Generator().manual_seed(0))
    assert torch.equal(changed[1::2], original[1::2])  # not chosen: untouched
    assert not torch.allclose(changed[0::2], original[0::2])
    torch.testing.assert_close(changed.mean(dim=(2, 3)), original.mean(dim=(2, 3)), atol=1e-5, rtol=0)


def test_camera_augmentation_rotates():
    bar = torch.zeros(64, 3, 32, 32)
    bar[:, :, :, 15:17] = 1.0  # a vertical bar: a pure shift or zoom keeps it vertical
    moved = augment(bar, torch.Generator().manual_seed(0), "camera")
    shifted = augment(bar, torch.Generator().manual_seed(0), "on")
    tilt = lambda batch: (batch[:, 0, 2:8].mean(dim=1) - batch[:, 0, 24:30].mean(dim=1)).abs().sum(dim=1)  # noqa: E731
    assert tilt(moved).mean() > 2 * tilt(shifted).mean()
