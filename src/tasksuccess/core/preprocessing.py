"""How frames become network input; saved with every model so that inference matches training."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
import torch.nn.functional as F

from tasksuccess.core.errors import ConfigError, DataError

MIN_IMAGE_SIZE, MAX_IMAGE_SIZE = 64, 1024


@dataclass(frozen=True)
class Preprocessing:
    """Resize to image_size x image_size (bilinear, antialiased) and scale to [0, 1], as the paper."""

    image_size: int = 160

    def __post_init__(self) -> None:
        size = self.image_size
        if not isinstance(size, int) or isinstance(size, bool) or not MIN_IMAGE_SIZE <= size <= MAX_IMAGE_SIZE:
            raise ConfigError(f"image_size must be a whole number from {MIN_IMAGE_SIZE} (the networks pool six times) "
                              f"to {MAX_IMAGE_SIZE}, got {size!r}")

    def to_dict(self) -> dict:
        return asdict(self)

    def resize(self, frames: np.ndarray) -> torch.Tensor:
        """uint8 T x H x W x 3 -> uint8 T x 3 x S x S, the compact form training keeps in memory."""
        frames = as_frame_batch(frames)
        if frames.shape[1:3] == (self.image_size, self.image_size):  # numpy's copy: no PyTorch threads for a frame
            return torch.from_numpy(np.ascontiguousarray(frames.transpose(0, 3, 1, 2)))
        tensor = torch.from_numpy(np.ascontiguousarray(frames)).permute(0, 3, 1, 2)
        resized = []
        for start in range(0, len(tensor), 256):
            chunk = tensor[start : start + 256].float()
            chunk = F.interpolate(chunk, size=(self.image_size, self.image_size), mode="bilinear", antialias=True, align_corners=False)
            resized.append(chunk.round_().clamp_(0, 255).to(torch.uint8))
        return torch.cat(resized)

    @staticmethod
    def scale(resized: torch.Tensor) -> torch.Tensor:
        """uint8 -> float in [0, 1]; channels-last (faster convolutions on CPU) for B x 3 x S x S."""
        scaled = resized.float() / 255.0
        return scaled.contiguous(memory_format=torch.channels_last) if scaled.ndim == 4 else scaled.contiguous()

    def resize_views(self, frames, cameras: list[str] | None) -> torch.Tensor:
        """Frames of a model's cameras -> uint8 T x 3 x S x S (no camera names) or T x V x 3 x S x S.

        `frames` is one camera's frames (an array) or, for named cameras, a `Demo`
        or a mapping of camera name -> frames (one frame each, or T frames each).
        """
        if cameras is None:
            return self.resize(frames)
        views = []
        missing = [camera for camera in cameras if hasattr(frames, "camera_frames") and camera not in frames.cameras]
        if missing:
            raise DataError(f"{frames.source or frames.name or 'demo'}: no camera {missing[0]!r} (it has: "
                            f"{', '.join(frames.cameras)}); this model reads {', '.join(cameras)}: where the data holds "
                            f"more cameras, read them with --camera {','.join(cameras)} or --camera all (camera=...)")
        for camera in cameras:
            if hasattr(frames, "camera_frames"):
                views.append(frames.camera_frames(camera))
            elif isinstance(frames, dict):
                if camera not in frames:
                    raise DataError(f"no frames of camera {camera!r} given (got: {', '.join(map(str, frames)) or 'none'}); "
                                    f"this model reads {', '.join(cameras)}")
                views.append(frames[camera])
            elif len(cameras) == 1:
                views.append(frames)
            else:
                raise DataError(f"this model reads {len(cameras)} cameras ({', '.join(cameras)}): pass a Demo or a "
                                "dict of camera name -> frames")
        resized = [self.resize(view) for view in views]
        if len({len(view) for view in resized}) > 1:
            raise DataError(f"the cameras' frame counts differ: {', '.join(f'{c} {len(v)}' for c, v in zip(cameras, resized))}")
        return torch.stack(resized, dim=1)


def as_frame_batch(frames) -> np.ndarray:
    """Accept one frame (H x W x 3), a list of frames or a T x H x W x 3 array: where every frame a user passes
    enters. RGBA frames (H x W x 4) are scored as their RGB (the alpha channel dropped, as a screen shows them);
    grayscale and channels-first frames are refused, naming their shape, as which axis is which would be a guess."""
    if isinstance(frames, (list, tuple)):
        frames = [np.asarray(frame) for frame in frames]
        for index, frame in enumerate(frames[1:], 1):
            if frame.shape != frames[0].shape:
                raise DataError(f"frames of one call must have one shape: frame 0 is {frames[0].shape}, frame {index} "
                                f"is {frame.shape} (resize them first, or score them in separate calls)")
        frames = np.stack(frames) if frames else np.zeros((0,))
    frames = np.asarray(frames)
    shape = frames.shape
    if frames.ndim == 3:
        frames = frames[None]
    if frames.ndim == 4 and frames.shape[-1] == 4:
        frames = frames[..., :3]
    if frames.ndim != 4 or frames.shape[-1] != 3:
        raise DataError(f"frames must be H x W x 3 (one frame) or T x H x W x 3 RGB, got shape {shape}"
                        f"{_shape_hint(shape)}")
    if not frames.shape[1] or not frames.shape[2]:
        raise DataError(f"frames must be at least 1 x 1 pixels, got shape {shape}")
    if frames.dtype != np.uint8:
        if np.issubdtype(frames.dtype, np.floating) and frames.size and frames.max() <= 1.0 and frames.min() >= 0.0:
            raise DataError("frames must be uint8 in 0..255; got floats in [0, 1] (multiply by 255 and cast to uint8)")
        raise DataError(f"frames must be uint8 in 0..255, got {frames.dtype}")
    return frames


def _shape_hint(shape: tuple) -> str:
    """What a refused frame shape most likely is, and how to make it H x W x 3."""
    if len(shape) == 2 or (len(shape) in (3, 4) and shape[-1] == 1):
        return " (grayscale? repeat it into 3 channels)"
    if len(shape) in (3, 4) and shape[-3] in (3, 4):
        return " (channels first? move the channel axis last)"
    return ""


def as_one_frame(frame) -> np.ndarray:
    """One H x W x 3 frame (or a batch that holds exactly one) as a batch of one; a stream reads frame by frame."""
    batch = as_frame_batch(frame)
    if len(batch) != 1:
        raise DataError(f"a stream's update takes one frame (H x W x 3), got a batch of {len(batch)}; "
                        "score many frames with predict_proba")
    return batch
