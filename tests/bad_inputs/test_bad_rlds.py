"""Bad input in RLDS / TFDS folders: the catalogue's chapter for the RLDS reader (`demos show` on each)."""

from __future__ import annotations

import json
import struct

import numpy as np
from catalogue import Catalogue, show
from catalogue import shared  # noqa: F401 (the fixture)
from helpers.images import image_bytes

from tasksuccess.demos.tfrecord import encode_example, encode_record, masked_crc

SHARD = "toy-train.tfrecord-00000-of-00001"
catalogue = Catalogue()
case = catalogue.case


def png(value: int, size: tuple[int, int] = (16, 16)) -> bytes:
    """A flat grey frame as PNG bytes."""
    return image_bytes(np.full((*size, 3), value, np.uint8))


def steps(count: int = 4, **replaced) -> dict:
    features = {"steps/observation/image": [png(40 * step) for step in range(count)],
                "steps/reward": [float(step == count - 1) for step in range(count)],
                "steps/is_terminal": [int(step == count - 1) for step in range(count)]}
    return {**features, **replaced}


def rlds_folder(tmp, *records: bytes, shard: str = SHARD, features: str | None = None):
    """A TFDS version folder `toy/1.0.0` with one shard of the given records (each the bytes of one episode)."""
    root = tmp / "toy" / "1.0.0"
    root.mkdir(parents=True)
    (root / "dataset_info.json").write_text(json.dumps({"name": "toy", "version": "1.0.0"}))
    image = {"pythonClassName": "tensorflow_datasets.core.features.image_feature.Image", "image": {}}
    tree = {"featuresDict": {"features": {"steps": {"sequence": {"feature": {"featuresDict": {"features": {
        "observation": {"featuresDict": {"features": {"image": image}}}}}}}}}}}
    (root / "features.json").write_text(features if features is not None else json.dumps(tree))
    (root / shard).write_bytes(b"".join(records))
    return root


def good(**replaced) -> bytes:
    return encode_record(encode_example(steps(**replaced)))


@case("holds RLDS versions 1.0.0; pass")
def dataset_name_folder_instead_of_its_version(tmp, shared, monkeypatch):
    root = rlds_folder(tmp, good())
    return show(root.parent)[0], root


@case("is cut short: its header says 4611686018427387904 bytes")
def record_length_of_two_to_the_62(tmp, shared, monkeypatch):
    header = struct.pack("<Q", 2**62)
    root = rlds_folder(tmp, good(), header + struct.pack("<I", masked_crc(header)) + bytes(16))
    return show(root)[0], root / SHARD


@case("the payload's CRC does not match")
def corrupt_record(tmp, shared, monkeypatch):
    record = bytearray(good())
    record[30] ^= 0xFF
    root = rlds_folder(tmp, bytes(record))
    return show(root)[0], root / SHARD


@case("not a tf.train.Example")
def record_that_is_not_an_example(tmp, shared, monkeypatch):
    root = rlds_folder(tmp, encode_record(b"\x0a\xff\xff\xff\x0f plain text"))
    return show(root)[0], root / SHARD


@case("all steps of an episode must have one size")
def step_images_of_two_sizes(tmp, shared, monkeypatch):
    images = [png(0), png(0), png(0, size=(8, 12)), png(0)]
    root = rlds_folder(tmp, good(**{"steps/observation/image": images}))
    return show(root)[0], root / SHARD


@case("steps/reward has 3 values for 6 steps")
def fewer_rewards_than_images(tmp, shared, monkeypatch):
    root = rlds_folder(tmp, good(count=6, **{"steps/reward": [0.0, 0.0, 1.0], "steps/is_terminal": [0] * 6}))
    return show(root)[0], root / SHARD


@case("is not a decodable image")
def step_image_that_does_not_decode(tmp, shared, monkeypatch):
    images = [png(0), b"\x89PNG\r\n\x1a\n not an image", png(0), png(0)]
    root = rlds_folder(tmp, good(**{"steps/observation/image": images}))
    return show(root)[0], root / SHARD


@case("no camera 'top'; its cameras: image")
def unknown_camera(tmp, shared, monkeypatch):
    root = rlds_folder(tmp, good())
    return [*show(root)[0], "--camera", "top"], root / SHARD


@case("has no steps/observation/image, which features.json declares")
def record_without_the_camera_features_json_declares(tmp, shared, monkeypatch):
    record = steps()
    record["steps/observation/other"] = record.pop("steps/observation/image")
    root = rlds_folder(tmp, encode_record(encode_example(record)))
    return show(root)[0], root / SHARD


@case("not valid JSON")
def features_json_that_is_not_json(tmp, shared, monkeypatch):
    root = rlds_folder(tmp, good(), features='{"featuresDict": ')
    return show(root)[0], root / "features.json"


@case("is not UTF-8 text")
def language_instruction_that_is_not_text(tmp, shared, monkeypatch):
    root = rlds_folder(tmp, good(**{"steps/language_instruction": [b"\xff\xfe"] * 4}))
    return show(root)[0], root / SHARD


@case("holds no *.tfrecord-* shards")
def version_folder_without_shards(tmp, shared, monkeypatch):
    root = rlds_folder(tmp, good())
    (root / SHARD).unlink()
    return show(root)[0], root


@case("holds splits test, val and none is 'train'")
def several_splits_and_no_train(tmp, shared, monkeypatch):
    root = rlds_folder(tmp, good(), shard="toy-val.tfrecord-00000-of-00001")
    (root / "toy-test.tfrecord-00000-of-00001").write_bytes(good())
    return show(root)[0], root


@case("holds 1 episodes but dataset_info.json says 3")
def shard_shorter_than_dataset_info_says(tmp, shared, monkeypatch):
    root = rlds_folder(tmp, good())
    (root / "dataset_info.json").write_text(json.dumps({"splits": [{"name": "train", "shardLengths": ["3"]}]}))
    return show(root)[0], root / SHARD


@case("is gzip-compressed")
def gzip_compressed_shard(tmp, shared, monkeypatch):
    import gzip

    root = rlds_folder(tmp, gzip.compress(good()))
    return show(root)[0], root / SHARD


@case("no episode 5")
def episode_that_is_not_there(tmp, shared, monkeypatch):
    root = rlds_folder(tmp, good())
    return [*show(root)[0], "--episodes", "5"], root


@case("holds 3 episodes (episode_000000, episode_000001, episode_000002) and predict scores one; choose it with "
      "--episodes INDEX")
def predict_on_several_episodes(tmp, shared, monkeypatch):
    root = rlds_folder(tmp, good(), good(count=5), good(count=6))
    return ["predict", str(shared.model), str(root)], root


@case("holds 2 episodes (episode_000001, episode_000002) and predict scores one")
def predict_on_several_episodes_chosen(tmp, shared, monkeypatch):
    root = rlds_folder(tmp, good(), good(count=5), good(count=6))
    return ["predict", str(shared.model), str(root), "--episodes", "1,2"], root


test_bad_input = catalogue.test()
