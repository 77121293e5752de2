"""Do RLDS JPEG frames read by tasksuccess match TensorFlow's own decode (what TFDS gives a user)?

TensorFlow cannot live in the project's environment, so it runs in a separate one:

    python3 -m venv /tmp/tfvenv && /tmp/tfvenv/bin/pip install tensorflow-cpu
    .venv/bin/python benchmarks/rlds_jpeg_decode.py --tensorflow-python /tmp/tfvenv/bin/python

It encodes frames (synthetic demos and a gradient scene at 64 and 160 px; JPEG
quality 50, 75 and 95; 4:2:0 and 4:4:4 chroma; grayscale) as the steps of a TFDS
folder, reads that folder with `read_demos` (the RLDS reader), decodes the same
bytes in TensorFlow with `tf.io.decode_jpeg` (default dct_method "": INTEGER_FAST)
and `tf.io.decode_image(channels=3)` (what TFDS's Image feature calls), and prints
the difference per setting, with Pillow's accurate-DCT decode (what the reader
used before) beside it. The output is in rlds-jpeg-decode.txt next to this file.
"""

from __future__ import annotations

import argparse
import io
import json
import subprocess
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

from tasksuccess.demos import read_demos
from tasksuccess.demos.synthetic import synthesize
from tasksuccess.demos.tfrecord import encode_example, encode_record
from tasksuccess.evaluation.text_tables import format_table

DECODE = """
import sys, numpy as np, tensorflow as tf
folder = sys.argv[1]
jpegs = np.load(folder + "/jpegs.npy", allow_pickle=True)
out = {"decode_jpeg": [tf.io.decode_jpeg(data).numpy() for data in jpegs],
       "decode_image": [tf.io.decode_image(data, channels=3, expand_animations=False).numpy() for data in jpegs]}
np.savez(folder + "/tensorflow.npz", **{f"{kind}_{index}": frame for kind, frames in out.items()
                                        for index, frame in enumerate(frames)})
print(tf.__version__)
"""


def gradient_scene(count: int, size: int) -> np.ndarray:
    """Sharp edges on smooth ramps: where DCT methods part most."""
    y, x = np.mgrid[0:size, 0:size]
    frames = np.zeros((count, size, size, 3), np.uint8)
    for index in range(count):
        frames[index, ..., 0] = (x * 3) % 256
        frames[index, ..., 1] = (y * 3) % 256
        frames[index, ..., 2] = 80
        left = (index * 5) % (size - size // 5)
        frames[index, size // 3: size // 2, left: left + size // 5] = 250
    return frames


def scenes() -> dict[str, np.ndarray]:
    return {f"synthetic {size} px": np.concatenate([demo.frames[::6] for demo in synthesize(2, seed=0, size=size)])
            for size in (64, 160)} | {f"gradient {size} px": gradient_scene(6, size) for size in (64, 160)}


def encode(frame: np.ndarray, quality: int, subsampling: int, gray: bool) -> bytes:
    image = Image.fromarray(frame).convert("L") if gray else Image.fromarray(frame)
    buffer = io.BytesIO()
    image.save(buffer, format="JPEG", quality=quality, subsampling=subsampling)
    return buffer.getvalue()


def rlds_folder(root: Path, jpegs: list[bytes]) -> Path:
    """One episode whose steps are the JPEGs (frames of one size only: a step of its own size per episode)."""
    root.mkdir(parents=True)
    (root / "dataset_info.json").write_text(json.dumps({"name": "jpeg", "version": "1.0.0"}))
    record = encode_example({"steps/observation/image": jpegs, "steps/reward": [0.0] * len(jpegs)})
    (root / "jpeg-train.tfrecord-00000-of-00001").write_bytes(encode_record(record))
    return root


def difference(ours: list[np.ndarray], theirs: list[np.ndarray]) -> dict:
    gaps = np.concatenate([np.abs(a.astype(int) - b.astype(int)).ravel() for a, b in zip(ours, theirs)])
    return {"mean": f"{gaps.mean():.3f}", "max": int(gaps.max()), "equal %": f"{100 * np.mean(gaps == 0):.2f}"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tensorflow-python", required=True, help="a Python with tensorflow(-cpu) installed")
    args = parser.parse_args()
    settings = [(quality, subsampling, gray) for quality in (50, 75, 95) for subsampling in (2, 0)
                for gray in (False,)] + [(75, 2, True)]
    with tempfile.TemporaryDirectory() as folder:
        cases, jpegs = [], []
        for scene, frames in scenes().items():
            for quality, subsampling, gray in settings:
                encoded = [encode(frame, quality, subsampling, gray) for frame in frames]
                cases.append((scene, quality, subsampling, gray, len(jpegs), len(encoded)))
                jpegs += encoded
        np.save(Path(folder) / "jpegs.npy", np.array(jpegs, dtype=object), allow_pickle=True)
        version = subprocess.run([args.tensorflow_python, "-c", DECODE, folder], check=True, capture_output=True,
                                 text=True).stdout.strip()
        tensorflow = np.load(Path(folder) / "tensorflow.npz")
        rows, totals = [], {"ours": ([], []), "pillow": ([], [])}
        for number, (scene, quality, subsampling, gray, start, count) in enumerate(cases):
            steps = jpegs[start:start + count]
            (demo,) = read_demos(rlds_folder(Path(folder) / f"case{number}" / "1.0.0", steps), labels="none")
            theirs = [tensorflow[f"decode_image_{index}"] for index in range(start, start + count)]
            as_jpeg = [tensorflow[f"decode_jpeg_{index}"] for index in range(start, start + count)]
            assert all(np.array_equal(np.broadcast_to(a, b.shape), b) for a, b in zip(as_jpeg, theirs) if not gray)
            pillow = [np.asarray(Image.open(io.BytesIO(data)).convert("RGB")) for data in steps]
            ours = list(demo.frames)
            for name, frames in (("ours", ours), ("pillow", pillow)):
                totals[name][0].extend(frames)
                totals[name][1].extend(theirs)
            rows.append({"frames": f"{scene}, q{quality}, {'gray' if gray else ('4:2:0' if subsampling else '4:4:4')}",
                         **{f"tasksuccess {key}": value for key, value in difference(ours, theirs).items()},
                         **{f"Pillow {key}": value for key, value in difference(pillow, theirs).items()}})
        rows.append({"frames": f"all {len(jpegs)} frames",
                     **{f"tasksuccess {key}": value for key, value in difference(*totals["ours"]).items()},
                     **{f"Pillow {key}": value for key, value in difference(*totals["pillow"]).items()}})
    print(format_table(rows, list(rows[0]), title=f"Levels (0-255) from TensorFlow {version}'s decode_image "
                                                  f"(channels=3), per pixel and channel"))


if __name__ == "__main__":
    main()
