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


# What each existing strength drew at seed 0 before "erase" and "mix" were added: the image sums, a position-weighted
# sum, and the generator's next draw (so that no strength draws more or less than it did).
DRAWN_BEFORE = {"on": (9362.52734375, 144956.40625, 0.20812976360321045),
                "strong": (9703.6103515625, 150351.90625, 0.8137931227684021),
                "camera": (8905.2265625, 137848.984375, 0.584592342376709),
                "randconv": (9362.6513671875, 144848.375, 0.020669400691986084)}


@pytest.mark.parametrize("strength", list(DRAWN_BEFORE))
def test_existing_strengths_draw_exactly_as_before(strength):
    generator = torch.Generator().manual_seed(0)
    augmented = augment(images(), generator, strength)
    total, weighted, next_draw = DRAWN_BEFORE[strength]
    assert augmented.sum().item() == pytest.approx(total, rel=1e-6)
    assert (augmented * torch.arange(32.0)).sum().item() == pytest.approx(weighted, rel=1e-6)
    assert torch.rand(1, generator=generator).item() == next_draw


def changed_pixels(strength: str, batch: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """`strength`'s images, "on"'s from the same generator state, and where they differ (B x H x W)."""
    changed = augment(batch, torch.Generator().manual_seed(0), strength)
    plain = augment(batch, torch.Generator().manual_seed(0), "on")
    return changed, plain, (changed != plain).any(dim=1)


def bounding_box(mask: torch.Tensor) -> tuple[slice, slice]:
    rows, columns = mask.any(dim=1).nonzero().flatten(), mask.any(dim=0).nonzero().flatten()
    return slice(int(rows[0]), int(rows[-1]) + 1), slice(int(columns[0]), int(columns[-1]) + 1)


def test_erase_adds_noise_rectangles_to_what_on_draws():
    batch = images(32)
    erased, plain, changed = changed_pixels("erase", batch)
    per_image = changed.sum(dim=(1, 2))
    assert (per_image == 0).any() and (per_image > 0).sum() > len(batch) // 2  # two rectangles, each present half the time
    assert (per_image <= 2 * (0.35 * 32) ** 2).all()
    for image in per_image.nonzero().flatten():
        rows, columns = bounding_box(changed[image])
        assert erased[image, :, rows, columns].std() > 0.2  # noise, not a flat patch


def test_erase_rectangles_are_10_to_35_percent_of_each_side():
    from tasksuccess.training.augmentation import ERASE_SIDES, random_rectangles

    masks = random_rectangles(200, 40, 60, ERASE_SIDES, torch.Generator().manual_seed(0), torch.device("cpu"))[:, 0]
    for mask in masks:
        rows, columns = bounding_box(mask)
        assert mask[rows, columns].all() and mask.sum() == mask[rows, columns].numel()  # one full rectangle
        assert 4 <= rows.stop - rows.start <= 14 and 6 <= columns.stop - columns.start <= 21


def test_mix_pastes_one_rectangle_of_another_image_of_the_batch():
    batch = images(8)
    mixed, plain, changed = changed_pixels("mix", batch)
    sources = []
    for image in range(len(batch)):
        assert changed[image].any()  # the permutation moves every image
        rows, columns = bounding_box(changed[image])
        assert (rows.stop - rows.start) * (columns.stop - columns.start) <= 32 * 32 / 4
        outside = torch.ones(32, 32, dtype=torch.bool)
        outside[rows, columns] = False
        assert torch.equal(mixed[image][:, outside], plain[image][:, outside])
        patch = mixed[image, :, rows, columns]
        matches = [other for other in range(len(batch)) if torch.equal(plain[other, :, rows, columns], patch)]
        assert matches and image not in matches
        sources.append(matches[0])
    assert sorted(sources) == list(range(len(batch)))  # a permutation of the batch


def test_mix_pastes_the_same_camera_view_of_another_frame():
    views = torch.stack([images(4), 1.0 - images(4)], dim=1)  # 4 frames x 2 views
    mixed = augment(views, torch.Generator().manual_seed(0), "mix")
    plain = augment(views, torch.Generator().manual_seed(0), "on")
    for frame in range(4):
        for view in range(2):
            changed = (mixed[frame, view] != plain[frame, view]).any(dim=0)
            rows, columns = bounding_box(changed)
            patch = mixed[frame, view, :, rows, columns]
            assert any(torch.equal(plain[other, view, :, rows, columns], patch) for other in range(4) if other != frame)
