"""Training-time augmentation, seeded by a generator.

"on": a random shift/crop and brightness, contrast and saturation jitter.
"strong" goes towards what a new scene brings: larger shifts (a moved camera),
stronger jitter and a random colour mix (other lights, a colour cast), blur and
noise (another camera), and a few flat-coloured patches (distractors).
"camera": "on" with small rotations and larger shifts and zooms (a camera that
moved). "randconv": "on" with random convolutions (Xu et al., ICLR 2021): half
of the images pass through a random 1x1, 3x3 or 5x5 convolution, rescaled to
their own mean and spread and blended with the original, so that textures and
colours change while shapes stay.

Two more break the shortcut of judging success by where the arm is (issue 37):
"erase": "on" with random erasing: two rectangles per image, each present with
probability 0.5 and 10-35% of each side of the image, filled with uniform noise,
so that no one region (the arm's end pose) decides alone. "mix": "on" with a
rectangle (10-50% of each side, so at most a quarter of the image) pasted from
another frame of the same batch at the same place (a seeded permutation that
moves every frame; with several cameras, the same camera's view), so that another
moment's arm or object shows in the frame; each image keeps its own label.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

ON = dict(shift=0.08, jitter=0.2, mix=0.0, blur=0.0, noise=0.0, patches=0, rotate=0.0, randconv=0.0, erase=0,
          paste=False)
STRENGTHS = {  # shift, jitter, colour mix, blur probability, noise, patches, rotation (degrees), randconv probability,
    # erased rectangles, a rectangle pasted from another frame
    "on": ON,
    "strong": {**ON, "shift": 0.15, "jitter": 0.4, "mix": 0.15, "blur": 0.3, "noise": 0.03, "patches": 2},
    "camera": {**ON, "shift": 0.12, "rotate": 8.0},
    "randconv": {**ON, "randconv": 0.5},
    "erase": {**ON, "erase": 2},
    "mix": {**ON, "paste": True},
}
RANDCONV_KERNELS = (1, 3, 5)
ERASE_SIDES = (0.1, 0.35)  # an erased rectangle's height and width, as shares of the image's
PASTE_SIDES = (0.1, 0.5)  # a pasted rectangle's: at most a quarter of the image


def random_rectangles(count: int, height: int, width: int, sides: tuple[float, float], generator: torch.Generator,
                      device: torch.device) -> torch.Tensor:
    """B x 1 x H x W masks, one rectangle per image, its height and width each a random share in `sides`."""
    low, high = sides
    shares = low + (high - low) * torch.rand(count, 2, generator=generator)
    tall, wide = (shares[:, 0] * height).long().clamp(min=1), (shares[:, 1] * width).long().clamp(min=1)
    top = (torch.rand(count, generator=generator) * (height - tall + 1)).long()
    left = (torch.rand(count, generator=generator) * (width - wide + 1)).long()
    rows, columns = torch.arange(height)[None, :], torch.arange(width)[None, :]
    inside_rows = (rows >= top[:, None]) & (rows < (top + tall)[:, None])
    inside_columns = (columns >= left[:, None]) & (columns < (left + wide)[:, None])
    return (inside_rows[:, :, None] & inside_columns[:, None, :])[:, None].to(device)


def random_erasing(images: torch.Tensor, rectangles: int, generator: torch.Generator) -> torch.Tensor:
    """Up to `rectangles` rectangles of uniform noise per image, each present with probability 0.5."""
    count, _, height, width = images.shape
    for _ in range(rectangles):
        inside = random_rectangles(count, height, width, ERASE_SIDES, generator, images.device)
        present = (torch.rand(count, 1, 1, 1, generator=generator) < 0.5).to(images.device)
        noise = torch.rand(images.shape, generator=generator).to(images.device)
        images = torch.where(inside & present, noise, images)
    return images


def paste_from_other_frames(images: torch.Tensor, views: int, generator: torch.Generator) -> torch.Tensor:
    """Each image with a rectangle of the same view of another frame of the batch, at the same place.

    The images are frames' views in order (`views` per frame); the frame each one
    copies from follows a random cycle through the batch, so every frame gets
    another's pixels. A batch of one frame has no other: it is left as it is.
    """
    frames = len(images) // views
    if frames < 2:
        return images
    order = torch.randperm(frames, generator=generator)
    source = torch.empty_like(order)
    source[order] = order.roll(-1)
    source = (source[:, None] * views + torch.arange(views)).flatten().to(images.device)
    _, _, height, width = images.shape
    inside = random_rectangles(len(images), height, width, PASTE_SIDES, generator, images.device)
    return torch.where(inside, images[source], images)


def random_convolution(images: torch.Tensor, chosen: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """Each chosen image through its own random convolution (one kernel size per batch), back at its mean and
    spread per channel, blended with the original by a random share."""
    count, channels, height, width = images.shape
    size = RANDCONV_KERNELS[int(torch.randint(len(RANDCONV_KERNELS), (1,), generator=generator))]
    weight = torch.randn(count * channels, channels, size, size, generator=generator) / (channels * size * size) ** 0.5
    convolved = F.conv2d(F.pad(images.reshape(1, count * channels, height, width), [size // 2] * 4, mode="reflect"),
                         weight.to(images.device), groups=count).reshape(images.shape)
    mean, spread = images.mean(dim=(2, 3), keepdim=True), images.std(dim=(2, 3), keepdim=True)
    convolved = (convolved - convolved.mean(dim=(2, 3), keepdim=True)) / (convolved.std(dim=(2, 3), keepdim=True) + 1e-6)
    convolved = convolved * spread + mean
    share = torch.rand(count, 1, 1, 1, generator=generator).to(images.device) * chosen
    return share * convolved + (1.0 - share) * images


def augment(images: torch.Tensor, generator: torch.Generator, strength: str = "on", views: int = 1) -> torch.Tensor:
    """Images are float B x 3 x S x S (or B x V x 3 x S x S) in [0, 1]; each image gets its own crop and colours.

    `views`: how many consecutive images are one frame's camera views (set here for B x V input), so that "mix"
    pastes from another frame, never from another view of the same one."""
    if images.ndim == 5:  # several camera views: every view on its own
        return augment(images.flatten(0, 1), generator, strength, views=images.shape[1]).unflatten(0, images.shape[:2])
    settings = STRENGTHS[strength]
    count, _, height, width = images.shape
    device = images.device

    def uniform(low: float, high: float, *shape: int) -> torch.Tensor:
        return (low + (high - low) * torch.rand(count, *shape, generator=generator)).to(device)

    shift, jitter = settings["shift"], settings["jitter"]
    scale = uniform(1.0 - shift, 1.0)
    theta = torch.zeros(count, 2, 3, device=device)
    theta[:, 0, 0] = theta[:, 1, 1] = scale
    if settings["rotate"]:  # drawn only when asked, so that "on" and "strong" draw what they always drew
        angle = uniform(-settings["rotate"], settings["rotate"]) * (torch.pi / 180.0)
        theta[:, 0, 0] = theta[:, 1, 1] = scale * torch.cos(angle)
        theta[:, 0, 1], theta[:, 1, 0] = -scale * torch.sin(angle), scale * torch.sin(angle)
    theta[:, :, 2] = uniform(-shift, shift, 2)
    grid = F.affine_grid(theta, list(images.shape), align_corners=False)
    images = F.grid_sample(images, grid, mode="bilinear", padding_mode="border", align_corners=False)

    images = images * uniform(1.0 - jitter, 1.0 + jitter, 1, 1, 1)
    mean = images.mean(dim=(1, 2, 3), keepdim=True)
    images = (images - mean) * uniform(1.0 - jitter, 1.0 + jitter, 1, 1, 1) + mean
    gray = images.mean(dim=1, keepdim=True)
    images = (images - gray) * uniform(1.0 - jitter, 1.0 + jitter, 1, 1, 1) + gray
    if settings["randconv"]:
        images = random_convolution(images, (uniform(0.0, 1.0, 1, 1, 1) < settings["randconv"]).float(), generator)
    if settings["mix"]:
        mix = torch.eye(3, device=device) + uniform(-settings["mix"], settings["mix"], 3, 3)
        images = torch.einsum("bij,bjhw->bihw", mix, images)
    if settings["blur"]:
        blurred = F.avg_pool2d(F.pad(images, (1, 1, 1, 1), mode="replicate"), 3, stride=1)
        chosen = (uniform(0.0, 1.0, 1, 1, 1) < settings["blur"]).float()
        images = chosen * blurred + (1.0 - chosen) * images
    if settings["noise"]:
        noise = torch.randn(images.shape, generator=generator).to(device)
        images = images + uniform(0.0, settings["noise"], 1, 1, 1) * noise
    for _ in range(settings["patches"]):
        side = (uniform(0.05, 0.2, 1) * width).long()
        left = (uniform(0.0, 1.0, 1) * (width - side)).long()
        top = (uniform(0.0, 1.0, 1) * (height - side)).long()
        columns = torch.arange(width, device=device)[None, :]
        rows = torch.arange(height, device=device)[None, :]
        inside = (((columns >= left) & (columns < left + side))[:, None, :]
                  & ((rows >= top) & (rows < top + side))[:, :, None])[:, None]
        present = uniform(0.0, 1.0, 1, 1, 1) < 0.5
        images = torch.where(inside & present, uniform(0.0, 1.0, 3, 1, 1), images)
    if settings["erase"]:
        images = random_erasing(images, settings["erase"], generator)
    if settings["paste"]:
        images = paste_from_other_frames(images, views, generator)
    return images.clamp(0.0, 1.0).contiguous(memory_format=torch.channels_last)
