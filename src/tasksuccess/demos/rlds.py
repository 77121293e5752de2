"""RLDS / Open X-Embodiment episodes from TFDS folders, read without TensorFlow.

A TFDS version folder (`<name>/<version>/`) holds `dataset_info.json`,
`features.json` and shards named `<name>-<split>.tfrecord-NNNNN-of-MMMMM`. Each
record is one episode: the TFRecord framing (uint64 length, masked CRC32C of the
length, the payload, masked CRC32C of the payload; both checked) around a
`tf.train.Example` protobuf, parsed here by hand, whose flattened keys hold the
steps (`steps/observation/image`: encoded PNG/JPEG per step, `steps/reward`,
`steps/is_terminal`, `steps/language_instruction`, ...); `tfrecord.py` reads both.
JPEG steps decode as TFDS decodes them (`images.decode_like_tensorflow`), so the
frames are the ones a user compares them with, not a level or more off.

The path may be the version folder or one shard file of it (people often copy a
few shards of a large data set); the dataset's name folder, which holds version
folders, is refused with the path to pass instead. A shard holding fewer episodes
than `dataset_info.json`'s `shardLengths` says (a copy cut at a record boundary
passes every CRC) is refused too.

Options: `camera` (an image feature, `image` or `steps/observation/image`), `split` (default `train`,
or the only split; `all` reads every split), `episodes` (comma-separated indices
in shard order within what is read) and `labels`: `reward` (success from the
first step with reward > 0; the default), `terminal` (the last step of an episode
that ended in a terminal state), or `none`; `fps`, the rate the steps were
recorded at (RLDS does not record one; 10 unless given). A step feature
`language_instruction` becomes the demo's task.

The default camera is chosen by a rule, said in a warning when there are several:
a primary camera's name first (`PRIMARY_CAMERAS`, the scene cameras of Open
X-Embodiment's data sets, in that order), then the largest image (its step 0),
then the first name. Neither order on disk says which camera the author meant:
TFDS writes `features.json` sorted by name (berkeley_autolab_ur5's `hand_image`
before its `image`) and a protobuf's key order means nothing.
"""

from __future__ import annotations

import functools
import io
import re
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tasksuccess.demos.demo import Demo
from tasksuccess.demos.formats import episode_indices, register_format
from tasksuccess.demos.images import decode_like_tensorflow
from tasksuccess.demos.lazy import DemoEntry, FrameCollector
from tasksuccess.demos.tfrecord import parse_example, record_at, tfrecords
from tasksuccess.core.errors import ConfigError, DataError, DataWarning
from tasksuccess.core.json_files import read_json

INFO_FILE = "dataset_info.json"
FEATURES_FILE = "features.json"
IMAGE_MAGIC = (b"\x89PNG\r\n\x1a\n", b"\xff\xd8")  # PNG, JPEG
DEFAULT_FPS = 10.0  # RLDS does not record a frame rate
DEFAULT_SPLIT = "train"
ALL_SPLITS = "all"
LABEL_RULES = ("reward", "terminal", "none")
TASK_KEYS = ("steps/language_instruction", "steps/observation/natural_language_instruction")
SHARD_NUMBER = re.compile(r"-(\d+)-of-(\d+)$")
# The scene (not wrist) camera of Open X-Embodiment's data sets, by the names they use, e.g. fractal's and
# berkeley_autolab_ur5's image, language_table's rgb, taco_play's rgb_static, viola's agentview_rgb, roboturk's
# front_rgb, DROID's exterior_image_1_left, bridge's image_0, fmb's image_side_1, roboset's image_left
PRIMARY_CAMERAS = ("image", "rgb", "rgb_static", "agentview_image", "agentview_rgb", "front_rgb", "front_image",
                   "image_front", "exterior_image_1_left", "image_0", "image_1", "image_side_1", "image_left",
                   "highres_image", "static_image")
DEFAULT_CAMERA_RULE = "a primary camera's name first, then the largest image, then the first name"


def _example(payload: bytes, where: str) -> dict:
    try:
        return parse_example(payload)
    except (ValueError, struct.error) as error:  # UnicodeDecodeError is a ValueError
        raise DataError(f"{where}: not a tf.train.Example ({error})") from None


# ---- the TFDS folder: shards, splits, features.json, dataset_info.json -------------------------


@dataclass(frozen=True)
class Shard:
    """One `<name>-<split>.tfrecord-NNNNN-of-MMMMM` file; index and count are None when the name has none."""

    path: Path
    split: str
    index: int | None
    count: int | None

    @staticmethod
    def of(path: Path) -> Shard:
        stem, _, rest = path.name.partition(".tfrecord")
        numbers = SHARD_NUMBER.search(rest)
        return Shard(path, stem.rsplit("-", 1)[-1],
                     int(numbers[1]) if numbers else None, int(numbers[2]) if numbers else None)


def is_shard(path: Path) -> bool:
    return ".tfrecord" in path.name and not path.name.startswith(".")


def _children(path: Path) -> list[Path]:
    from tasksuccess.demos.kitchen import natural_key

    try:
        return sorted(path.iterdir(), key=lambda child: natural_key(child.name))
    except OSError as error:
        raise DataError(f"{path}: cannot be read ({error.strerror or error})") from None


def shards(path: Path) -> list[Path]:
    return [child for child in _children(path) if is_shard(child) and child.is_file()]


def _is_version_folder(path: Path) -> bool:
    """A TFDS version folder: dataset_info.json beside shards or features.json.

    features.json alone also counts, so a folder whose shards are missing is named as
    such; a Hugging Face `save_to_disk` folder has dataset_info.json but no features.json.
    """
    return path.is_dir() and (path / INFO_FILE).is_file() and ((path / FEATURES_FILE).is_file() or bool(shards(path)))


def _versions(path: Path) -> list[str]:
    return [child.name for child in _children(path) if _is_version_folder(child)]


def holds_rlds(path: Path) -> bool:
    """A version folder, a shard file, or a dataset's name folder (so that its reader says which folder to pass)."""
    try:
        if path.is_file():
            return is_shard(path)
        return _is_version_folder(path) or (path.is_dir() and bool(_versions(path)))
    except (OSError, DataError):
        return False


def _json(path: Path) -> object | None:
    """A JSON file's content; None when it is absent."""
    if not path.is_file():
        return None
    return read_json(path)


def _image_features(node: object, prefix: str = "") -> list[str]:
    """Flattened keys of the Image features in a features.json tree, in its order (TFDS keeps the order declared).

    A FeaturesDict nests under `featuresDict.features`; a Dataset or Sequence (the
    steps) under `sequence.feature`, with no key of its own, as TFDS flattens them.
    """
    if not isinstance(node, dict):
        return []
    if isinstance(node.get("image"), dict) or str(node.get("pythonClassName", "")).endswith(".Image"):
        return [prefix] if prefix else []
    if isinstance(node.get("sequence"), dict):
        return _image_features(node["sequence"].get("feature"), prefix)
    features = node.get("featuresDict", {}).get("features") if isinstance(node.get("featuresDict"), dict) else None
    if not isinstance(features, dict):
        return []
    return [key for name, child in features.items()
            for key in _image_features(child, f"{prefix}/{name}" if prefix else str(name))]


def _step_images(folder: Path) -> list[str] | None:
    """The step image keys features.json declares, in its order; None without features.json or when it names none."""
    tree = _json(folder / FEATURES_FILE)
    if tree is None:
        return None
    try:
        keys = [key for key in _image_features(tree) if key.startswith("steps/")]
    except RecursionError:
        raise DataError(f"{folder / FEATURES_FILE}: nested too deeply to be a TFDS feature tree") from None
    return keys or None


def _shard_lengths(folder: Path) -> dict[str, list[int]]:
    """Episodes per shard of each split, as dataset_info.json states them ({} where it states none)."""
    info = _json(folder / INFO_FILE)
    splits = info.get("splits") if isinstance(info, dict) else None
    lengths = {}
    for split in splits if isinstance(splits, list) else []:
        if not isinstance(split, dict):
            continue
        name, counts = split.get("name"), split.get("shardLengths")
        if isinstance(name, str) and isinstance(counts, list) and all(_is_count(count) for count in counts):
            lengths[name] = [int(count) for count in counts]
    return lengths


def _is_count(value: object) -> bool:
    """TFDS writes shard lengths as decimal strings ("12"); a hand-made file may hold ints."""
    if isinstance(value, str):
        return value.isascii() and value.isdecimal()
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _chosen_shards(path: Path, split: str | None) -> tuple[Path, list[Shard]]:
    """The version folder and the shards of the split asked for (see the module docstring for the defaults)."""
    if path.is_file():
        shard = Shard.of(path)
        if split not in (None, ALL_SPLITS, shard.split):
            raise ConfigError(f"{path}: is a shard of split {shard.split!r}, not {split!r}")
        return path.parent, [shard]
    if not _is_version_folder(path):
        versions = _versions(path) if path.is_dir() else []
        if versions:
            raise DataError(f"{path}: holds RLDS versions {', '.join(versions)}; pass {path / versions[-1]}")
        raise DataError(f"{path}: not an RLDS / TFDS folder (no {INFO_FILE} beside *.tfrecord-* shards)")
    found = [Shard.of(child) for child in shards(path)]
    if not found:
        raise DataError(f"{path}: holds no *.tfrecord-* shards")
    splits = list(dict.fromkeys(shard.split for shard in found))
    if split is None:
        if DEFAULT_SPLIT in splits or len(splits) == 1:
            split = DEFAULT_SPLIT if DEFAULT_SPLIT in splits else splits[0]
        else:
            raise ConfigError(f"{path}: holds splits {', '.join(splits)} and none is {DEFAULT_SPLIT!r}; choose one "
                              f"with split=NAME, or split={ALL_SPLITS} for every split")
    if split != ALL_SPLITS and split not in splits:
        raise ConfigError(f"{path}: no split {split!r}; its splits: {', '.join(splits)} (or {ALL_SPLITS})")
    return path, [shard for shard in found if split == ALL_SPLITS or shard.split == split]


# ---- one episode -------------------------------------------------------------------------------


def _camera_key(camera: str) -> str:
    return camera if camera.startswith("steps/") else f"steps/observation/{camera}"


def _camera_name(key: str) -> str:
    return key.removeprefix("steps/observation/")


def _cameras(example: dict, declared: list[str] | None) -> list[str]:
    """The step image keys: those features.json declares, else those whose step 0 is PNG or JPEG bytes."""
    return declared or [key for key, values in example.items() if key.startswith("steps/") and values
                        and isinstance(values[0], bytes) and values[0].startswith(IMAGE_MAGIC)]


def _pixels(values: list | None) -> int:
    """Width x height of a camera's step 0, read from the image's header (0 where it has none)."""
    from PIL import Image

    try:
        with Image.open(io.BytesIO(values[0])) as image:
            return image.width * image.height
    except Exception:  # noqa: BLE001 - not an image: the decode names it if this camera is read
        return 0


def _default_camera(example: dict, images: list[str]) -> str:
    """The camera read when none is asked for, by DEFAULT_CAMERA_RULE (the module docstring says why)."""
    primary = [key for name in PRIMARY_CAMERAS for key in images if _camera_name(key) == name]
    if primary:
        return primary[0]
    return min(images, key=lambda key: (-_pixels(example.get(key)), key))


def _say_default_camera(path: Path, images: list[str], key: str) -> None:
    if len(images) > 1:
        warnings.warn(f"{path}: cameras {', '.join(sorted(_camera_name(image) for image in images))}; reading "
                      f"{_camera_name(key)!r} ({DEFAULT_CAMERA_RULE}); choose another with camera=NAME",
                      DataWarning, stacklevel=2)


def _camera(example: dict, camera: str | None, declared: list[str] | None, where: str) -> str:
    """The step image key to read: the one asked for, else the default camera."""
    images = _cameras(example, declared)
    if camera is not None:
        key = _camera_key(camera)
        if key not in images:
            names = ", ".join(_camera_name(image) for image in images) or "none"
            raise ConfigError(f"{where}: no camera {camera!r}; its cameras: {names}")
    elif images:
        key = _default_camera(example, images)
    else:
        raise DataError(f"{where}: holds no step images (no steps/observation/... of PNG or JPEG bytes)")
    if key not in example:
        raise DataError(f"{where}: has no {key}, which {FEATURES_FILE} declares")
    return key


def _decode_images(values: list, key: str, where: str, image_size: int | None) -> np.ndarray:
    from PIL import Image

    frames = FrameCollector(image_size)
    first = None
    for step, value in enumerate(values):
        try:
            frame = decode_like_tensorflow(value)
        except Image.DecompressionBombError as error:
            raise DataError(f"{where}: {key} of step {step} is too large to be a camera frame ({error})") from None
        except Exception:  # noqa: BLE001 - any undecodable image
            raise DataError(f"{where}: {key} of step {step} is not a decodable image") from None
        if first is not None and frame.shape != first.shape:
            raise DataError(f"{where}: {key} of step {step} is {frame.shape[1]}x{frame.shape[0]} but step 0 is "
                            f"{first.shape[1]}x{first.shape[0]}; all steps of an episode must have one size")
        first = frame if first is None else first
        frames.add(frame)
    return frames.stack()


def _step_numbers(example: dict, name: str, steps: int, key: str, where: str) -> list | None:
    """A per-step number's values, refused unless there is one number per step of the camera."""
    values = example.get(name)
    if values is not None and len(values) != steps:
        raise DataError(f"{where}: {name} has {len(values)} values for {steps} steps of {key}")
    if values and not isinstance(values[0], (int, float)):
        raise DataError(f"{where}: {name} holds bytes, not numbers")
    return values


def _labels(example: dict, steps: int, rule: str, key: str, where: str) -> np.ndarray | None:
    terminal = _step_numbers(example, "steps/is_terminal", steps, key, where)
    if rule == "none":
        return None
    labels = np.zeros(steps, dtype=bool)
    if rule == "reward":
        reward = _step_numbers(example, "steps/reward", steps, key, where)
        if reward is None:
            raise DataError(f"{where}: has no steps/reward; use labels='terminal' or 'none'")
        positive = np.flatnonzero(np.asarray(reward, dtype=np.float64) > 0)
        if len(positive):
            labels[positive[0]:] = True
    elif terminal and terminal[-1]:  # the terminal rule
        labels[-1] = True
    return labels


def _task(example: dict, where: str) -> str:
    """The episode's language instruction (its first step's), as the demo's task; "" when it has none."""
    for key in TASK_KEYS:
        values = example.get(key)
        if values:
            if not isinstance(values[0], bytes):
                raise DataError(f"{where}: {key} holds numbers, not text")
            try:
                return values[0].decode("utf-8").strip()
            except UnicodeDecodeError:
                raise DataError(f"{where}: {key} of step 0 is not UTF-8 text") from None
    return ""


# Priority 20: after LeRobot, before the layouts that hold videos or any folder.
@register_format("rlds", detect=holds_rlds, priority=20,
                 description="RLDS / Open X-Embodiment TFDS folder (dataset_info.json, features.json and "
                             "*.tfrecord-* shards), or one shard file",
                 option_help={"camera": "an image feature, e.g. image or wrist_image (default: a primary camera's "
                                        "name, e.g. image, rgb or agentview_image, else the largest image)",
                              "split": "the split to read, e.g. train, val, test, or all (default: train, or the only "
                                       "split)",
                              "episodes": "comma-separated episode indices within the split read (default: all)",
                              "labels": "reward (default), terminal or none",
                              "fps": "the rate the steps were recorded at (default: 10)"})
def find_rlds(path: Path, camera: str | None = None, split: str | None = None, episodes: str | None = None,
              labels: str = "reward", fps: float | None = None) -> list[DemoEntry]:
    """Every episode of the split (or those chosen) as a demo; the options are in the module docstring."""
    if labels not in LABEL_RULES:
        raise ConfigError(f"unknown RLDS label rule {labels!r}; rules: {', '.join(LABEL_RULES)}")
    chosen = episode_indices(episodes)
    folder, chosen_shards = _chosen_shards(path, split)
    declared = _step_images(folder)
    lengths = _shard_lengths(folder)
    entries, index = [], 0

    def load(shard: Shard, offset: int, number: int, index: int, image_size: int | None) -> Demo:
        where = f"{shard.path} episode {index}"
        example = _example(record_at(shard.path, offset, number), where)
        key = _camera(example, camera, declared, where)
        frames = _decode_images(example[key], key, where, image_size)
        return Demo(frames, _labels(example, len(frames), labels, key, where), fps=fps or DEFAULT_FPS,
                    task=_task(example, where), name=f"episode_{index:06d}", source=where,
                    camera=_camera_name(key),
                    metadata={"format": "rlds", "labels": labels, "split": shard.split,
                              "terminal": bool((example.get("steps/is_terminal") or [0])[-1])})

    for shard in chosen_shards:
        records = 0
        for number, (offset, payload) in enumerate(tfrecords(shard.path)):
            records += 1
            if chosen is None or index in chosen:
                where = f"{shard.path} episode {index}"
                example = _example(payload, where)
                key = _camera(example, camera, declared, where)
                if camera is None and not entries:
                    _say_default_camera(path, _cameras(example, declared), key)
                labelled = _labels(example, len(example[key]), labels, key, where) is not None  # a bad reward: now
                _task(example, where)
                entries.append(DemoEntry(f"episode_{index:06d}", where,
                                         functools.partial(load, shard, offset, number, index),
                                         frames=len(example[key]), labelled=labelled))
            index += 1
        stated = lengths.get(shard.split, [])
        if shard.index is not None and len(stated) == shard.count and shard.index < shard.count \
                and stated[shard.index] != records:
            raise DataError(f"{shard.path}: holds {records} episodes but {INFO_FILE} says {stated[shard.index]} "
                            f"(the file is truncated or from another version)")
    if chosen is not None and index and max(chosen) >= index:
        raise ConfigError(f"no episode {max(chosen)} in {path} ({index} episodes)")
    if not entries:
        raise DataError(f"{path}: holds no episodes")
    return entries
