"""Reading and writing single frames, with errors that name the file."""

from __future__ import annotations

import io
import os
import warnings
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from tasksuccess.core.errors import DataError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".webp", ".tif", ".tiff")


def is_image_file(path: Path) -> bool:
    """An image by its name; a dangling link counts too, so reading it names it instead of losing a frame."""
    return (path.is_file() or path.is_symlink()) and path.suffix.lower() in IMAGE_SUFFIXES \
        and not path.name.startswith(".")


def to_rgb(image: Image.Image) -> np.ndarray:
    """Any Pillow mode (RGBA, grayscale, 16-bit, palette, CMYK) as uint8 H x W x 3 RGB."""
    if image.mode in ("I;16", "I;16B", "I;16L", "I"):
        values = np.asarray(image, dtype=np.float64)
        top = 65535.0 if image.mode.startswith("I;16") or values.max() > 255 else 255.0
        gray = np.clip(values / top * 255.0 + 0.5, 0, 255).astype(np.uint8)
        return np.repeat(gray[..., None], 3, axis=-1)
    if image.mode == "F":
        gray = np.clip(np.asarray(image, dtype=np.float64), 0, 1) * 255.0 + 0.5
        return np.repeat(gray.astype(np.uint8)[..., None], 3, axis=-1)
    if image.mode in ("RGBA", "LA", "PA") or (image.mode == "P" and "transparency" in image.info):
        image = image.convert("RGBA")
        background = Image.new("RGBA", image.size, (0, 0, 0, 255))
        image = Image.alpha_composite(background, image)
    return np.asarray(image.convert("RGB"), dtype=np.uint8)


def decode_like_tensorflow(data: bytes) -> np.ndarray:
    """Encoded image bytes as uint8 H x W x 3 RGB, a JPEG decoded as TensorFlow (and so TFDS) decodes it.

    TensorFlow's decode_jpeg / decode_image use libjpeg-turbo's fast integer DCT
    (dct_method "" means INTEGER_FAST) with fancy upsampling; Pillow's accurate DCT
    lands 1.1 levels off on average, up to 14 (benchmarks/rlds-jpeg-decode.txt).
    simplejpeg bundles libjpeg-turbo and takes the same two settings: there, every
    pixel equals TensorFlow's. A JPEG it cannot decode (CMYK, 12-bit) and every
    other format go through Pillow. Pillow opens the image first either way, so its
    size limit refuses a decompression bomb before any decoding.
    """
    import simplejpeg

    with Image.open(io.BytesIO(data)) as image:
        if image.format == "JPEG" and image.mode in ("RGB", "L"):
            try:
                return simplejpeg.decode_jpeg(data, colorspace="RGB", fastdct=True, fastupsample=False)
            except ValueError:
                pass  # Pillow decodes what libjpeg-turbo refuses, or names it
        image.load()
        return to_rgb(image)


def read_image(path: str | Path) -> np.ndarray:
    path = Path(path)
    if path.is_symlink() and not path.exists():
        raise DataError(f"{path}: a symbolic link to {os.readlink(path)}, which does not exist")
    try:
        with warnings.catch_warnings():  # past Pillow's limit (89 megapixels) a frame is refused, not only warned of
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path) as image:
                image.load()
                return to_rgb(image)
    except FileNotFoundError:
        raise DataError(f"{path}: no such image file") from None
    except (PermissionError, IsADirectoryError) as error:
        raise DataError(f"{path}: cannot be read ({error.strerror or error})") from None
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as error:
        raise DataError(f"{path}: image too large to be a camera frame ({error})") from None
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError, EOFError, MemoryError) as error:
        raise DataError(f"{path}: not a readable image ({error})") from None


def write_image(path: str | Path, frame: np.ndarray) -> None:
    Image.fromarray(np.asarray(frame, dtype=np.uint8)).save(path)
