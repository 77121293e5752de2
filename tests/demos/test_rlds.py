"""The RLDS reader: TFDS version folders of tfrecord shards, their cameras, splits, labels and bad shards."""

import io
import json
import struct
import warnings

import numpy as np
import pytest
from helpers.images import image_bytes, smooth_frames
from PIL import Image

from tasksuccess.cli import main
from tasksuccess.core.errors import ConfigError, DataError, DataWarning
from tasksuccess.demos import detect_format, read_demos
from tasksuccess.demos.formats import find_demos
from tasksuccess.demos.tfrecord import encode_example, encode_record, masked_crc

PKG = "tensorflow_datasets.core.features."


def image_feature() -> dict:
    return {"pythonClassName": PKG + "image_feature.Image",
            "image": {"shape": {"dimensions": ["16", "16", "3"]}, "dtype": "uint8", "encodingFormat": "png"}}


def features_dict(features: dict) -> dict:
    return {"pythonClassName": PKG + "features_dict.FeaturesDict", "featuresDict": {"features": features}}


def features_json(cameras=("image",)) -> dict:
    """features.json as TFDS writes it: the steps are a Dataset of a FeaturesDict, cameras in the order given."""
    scalar = {"pythonClassName": PKG + "scalar.Scalar", "tensor": {"shape": {}, "dtype": "float32"}}
    observation = {camera: image_feature() for camera in cameras}
    observation["state"] = {"pythonClassName": PKG + "tensor_feature.Tensor",
                            "tensor": {"shape": {"dimensions": ["1"]}, "dtype": "float32"}}
    steps = features_dict({"observation": features_dict(observation), "reward": scalar, "is_first": scalar,
                           "is_terminal": scalar, "language_instruction": {"pythonClassName": PKG + "text_feature.Text",
                                                                           "text": {}}})
    return features_dict({"steps": {"pythonClassName": PKG + "dataset_feature.Dataset",
                                    "sequence": {"feature": steps, "length": "-1"}}})


def episode(length: int, first_reward: int | None, terminal: bool, **extra) -> bytes:
    frames = smooth_frames(length)
    reward = [float(first_reward is not None and t >= first_reward) for t in range(length)]
    return encode_example({"steps/observation/image": [image_bytes(frame) for frame in frames],
                           "steps/observation/state": [0.5] * length,
                           "steps/reward": reward,
                           "steps/is_first": [int(t == 0) for t in range(length)],
                           "steps/is_terminal": [int(terminal and t == length - 1) for t in range(length)], **extra})


def write_folder(root, shards: dict[str, bytes], features=None, info=None):
    """A TFDS version folder holding the given shard files (name -> the records' bytes)."""
    root.mkdir(parents=True)
    (root / "dataset_info.json").write_text(json.dumps(info or {"name": "toy", "version": "1.0.0"}))
    (root / "features.json").write_text(json.dumps(features or features_json()))
    for name, data in shards.items():
        (root / name).write_bytes(data)
    return root


def write_dataset(root):
    return write_folder(root, {"toy-train.tfrecord-00000-of-00002": encode_record(episode(6, 4, True))
                               + encode_record(episode(5, None, False)),
                               "toy-train.tfrecord-00001-of-00002": encode_record(episode(7, 2, True))})


def test_episodes_read_in_shard_order_with_lossless_frames_and_each_label_rule(tmp_path):
    root = write_dataset(tmp_path / "toy" / "1.0.0")
    assert detect_format(root) == "rlds"
    demos = read_demos(root)
    assert [len(demo) for demo in demos] == [6, 5, 7]
    np.testing.assert_array_equal(demos[0].frames, smooth_frames(6))  # PNG: lossless
    assert [demo.success_index for demo in demos] == [4, None, 2]  # reward > 0 from its first step on
    terminal = read_demos(root, labels="terminal")
    assert [demo.success.tolist().count(True) for demo in terminal] == [1, 0, 1] and terminal[0].success[-1]
    assert not read_demos(root, labels="none")[0].labelled
    assert [demo.name for demo in read_demos(root, episodes="2")] == ["episode_000002"]
    assert read_demos(root, fps=5)[0].fps == 5


def test_jpeg_steps_decode_as_tensorflow_decodes_them_not_as_pillow_does(tmp_path):
    """TF's decode_jpeg: libjpeg-turbo's fast integer DCT with fancy upsampling (benchmarks/rlds_jpeg_decode.py)."""
    simplejpeg = pytest.importorskip("simplejpeg")
    frames = smooth_frames(3)
    encoded = [image_bytes(frame, "JPEG", quality=75) for frame in frames[:2]]
    encoded.append(image_bytes(frames[2].mean(axis=-1).astype(np.uint8), "JPEG", quality=75))  # gray too
    record = encode_example({"steps/observation/image": encoded, "steps/reward": [0.0, 0.0, 1.0]})
    root = write_folder(tmp_path / "toy" / "1.0.0", {"toy-train.tfrecord-00000-of-00001": encode_record(record)})
    (demo,) = read_demos(root)
    like_tensorflow = np.stack([simplejpeg.decode_jpeg(data, colorspace="RGB", fastdct=True, fastupsample=False)
                                for data in encoded])
    np.testing.assert_array_equal(demo.frames, like_tensorflow)
    assert demo.frames.dtype == np.uint8 and demo.frames.shape == (3, 64, 64, 3)
    pillow = np.asarray(Image.open(io.BytesIO(encoded[0])).convert("RGB"))
    assert np.abs(pillow.astype(int) - demo.frames[0]).max() > 0  # the accurate DCT Pillow uses differs


def test_a_jpeg_that_libjpeg_turbo_cannot_convert_to_rgb_is_decoded_by_pillow(tmp_path):
    cmyk = Image.fromarray(smooth_frames(1)[0]).convert("CMYK")
    buffer = io.BytesIO()
    cmyk.save(buffer, format="JPEG", quality=90)
    record = encode_example({"steps/observation/image": [buffer.getvalue()], "steps/reward": [1.0]})
    root = write_folder(tmp_path / "toy" / "1.0.0", {"toy-train.tfrecord-00000-of-00001": encode_record(record)})
    (demo,) = read_demos(root)
    expected = np.asarray(Image.open(io.BytesIO(buffer.getvalue())).convert("RGB"))
    np.testing.assert_array_equal(demo.frames[0], expected)


def test_a_corrupt_or_truncated_tfrecord_is_named(tmp_path):
    root = write_dataset(tmp_path / "toy")
    shard = root / "toy-train.tfrecord-00001-of-00002"
    data = bytearray(shard.read_bytes())
    data[40] ^= 0xFF
    shard.write_bytes(bytes(data))
    with pytest.raises(DataError, match="00001-of-00002: record 0: the payload's CRC does not match"):
        read_demos(root)
    shard.write_bytes(bytes(data[:30]))
    with pytest.raises(DataError, match="cut short"):
        read_demos(root)
    with pytest.raises(ConfigError, match="unknown RLDS label rule"):
        read_demos(root, labels="success")


def two_camera_folder(root, cameras: dict[str, np.ndarray]):
    """One episode with the given cameras (name -> frames), features.json sorted by name as TFDS writes it."""
    record = encode_example({**{f"steps/observation/{name}": [image_bytes(frame) for frame in frames]
                                for name, frames in cameras.items()},
                             "steps/reward": [0.0] * (len(next(iter(cameras.values()))) - 2) + [1.0, 1.0]})
    return write_folder(root, {"toy-train.tfrecord-00000-of-00001": encode_record(record)},
                        features=features_json(cameras=sorted(cameras)))


def test_the_default_camera_is_the_primary_camera_not_the_first_in_features_json_or_the_record(tmp_path):
    """berkeley_autolab_ur5's layout: TFDS sorts features.json, so hand_image comes first; image is the scene."""
    hand = smooth_frames(4)[:, ::-1].copy()
    root = two_camera_folder(tmp_path / "toy" / "1.0.0", {"hand_image": hand, "image": smooth_frames(4)})
    with pytest.warns(DataWarning, match=r"cameras hand_image, image; reading 'image' \(a primary camera's name "
                                         r"first, then the largest image, then the first name\); choose another "
                                         r"with camera="):
        (demo,) = read_demos(root)
    assert demo.camera == "image"
    np.testing.assert_array_equal(demo.frames, smooth_frames(4))


def test_without_a_primary_camera_name_the_largest_image_then_the_first_name_is_the_default(tmp_path):
    small, large = smooth_frames(4, size=16), smooth_frames(4, size=32)
    with pytest.warns(DataWarning, match="reading 'cam_b'"):
        (demo,) = read_demos(two_camera_folder(tmp_path / "size" / "1.0.0", {"cam_a": small, "cam_b": large}))
    assert demo.camera == "cam_b"
    with pytest.warns(DataWarning, match="reading 'cam_a'"):
        (demo,) = read_demos(two_camera_folder(tmp_path / "name" / "1.0.0", {"cam_b": small, "cam_a": small}))
    assert demo.camera == "cam_a"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a camera asked for, or the only one, is read without a word
        read_demos(two_camera_folder(tmp_path / "asked" / "1.0.0", {"cam_a": small, "cam_b": large}), camera="cam_a")
        read_demos(two_camera_folder(tmp_path / "one" / "1.0.0", {"cam_a": small}))


def test_a_camera_is_read_by_its_name(tmp_path):
    wrist = smooth_frames(4)[:, ::-1].copy()
    root = two_camera_folder(tmp_path / "toy" / "1.0.0", {"wrist_image": wrist, "image": smooth_frames(4)})
    for camera in ("wrist_image", "steps/observation/wrist_image"):
        (demo,) = read_demos(root, camera=camera)
        assert demo.camera == "wrist_image"
        np.testing.assert_array_equal(demo.frames, wrist)
    with pytest.raises(ConfigError, match="no camera 'top'; its cameras: image, wrist_image"):
        read_demos(root, camera="top")
    with pytest.raises(ConfigError, match="no camera 'state'"):  # a feature, but not an image
        read_demos(root, camera="state")


def two_split_folder(root, splits=("train", "val")):
    return write_folder(root, {f"toy-{split}.tfrecord-00000-of-00001": encode_record(episode(3 + number, None, False))
                               for number, split in enumerate(splits)})


def test_the_split_defaults_to_train_and_all_reads_every_split(tmp_path):
    root = write_folder(tmp_path / "toy" / "1.0.0", {
        "toy-train.tfrecord-00000-of-00002": encode_record(episode(4, None, False)),
        "toy-train.tfrecord-00001-of-00002": encode_record(episode(5, None, False)),
        "toy-val.tfrecord-00000-of-00001": encode_record(episode(6, None, False)),
        "toy-test.tfrecord-00000-of-00001": encode_record(episode(7, None, False))})
    assert [len(demo) for demo in read_demos(root)] == [4, 5]
    assert [len(demo) for demo in read_demos(root, split="train")] == [4, 5]
    (val,) = read_demos(root, split="val")
    assert len(val) == 6 and val.metadata["split"] == "val" and val.name == "episode_000000"
    merged = read_demos(root, split="all")
    assert sorted(len(demo) for demo in merged) == [4, 5, 6, 7] and len({demo.name for demo in merged}) == 4
    assert [len(demo) for demo in read_demos(root, split="val", episodes="0")] == [6]
    with pytest.raises(ConfigError, match=r"no split 'validation'; its splits: test, train, val \(or all\)"):
        read_demos(root, split="validation")


def test_demos_show_reads_the_split_asked_for_and_names_the_camera(tmp_path, capsys):
    from tasksuccess.cli import main

    root = write_folder(tmp_path / "toy" / "1.0.0", {
        "toy-train.tfrecord-00000-of-00001": encode_record(episode(4, None, False)),
        "toy-val.tfrecord-00000-of-00001": encode_record(episode(6, None, False))})
    assert main(["demos", "show", str(root), "--split", "val"]) == 0
    out = capsys.readouterr().out
    assert "1 demos, 6 frames" in out and "image" in out.splitlines()[2]


def test_without_a_train_split_the_only_split_is_read_and_several_must_be_chosen(tmp_path):
    (only,) = read_demos(two_split_folder(tmp_path / "one", splits=("val",)))
    assert len(only) == 3
    with pytest.raises(ConfigError, match="holds splits test, val and none is 'train'; choose one with split=NAME"):
        read_demos(two_split_folder(tmp_path / "two", splits=("val", "test")))


def test_language_instruction_is_the_task(tmp_path):
    record = episode(3, 1, True, **{"steps/language_instruction": [b"put the cup in the sink"] * 3})
    root = write_folder(tmp_path / "toy" / "1.0.0", {"toy-train.tfrecord-00000-of-00001": encode_record(record)})
    assert read_demos(root)[0].task == "put the cup in the sink"
    no_text = write_folder(tmp_path / "plain" / "1.0.0",
                           {"toy-train.tfrecord-00000-of-00001": encode_record(episode(3, 1, True))})
    assert read_demos(no_text)[0].task == ""
    bad = episode(3, 1, True, **{"steps/language_instruction": [b"\xff\xfe"] * 3})
    bad_root = write_folder(tmp_path / "bad" / "1.0.0", {"toy-train.tfrecord-00000-of-00001": encode_record(bad)})
    with pytest.raises(DataError, match="episode 0: steps/language_instruction of step 0 is not UTF-8 text"):
        read_demos(bad_root)


def test_a_single_shard_file_reads_its_own_episodes(tmp_path):
    root = write_dataset(tmp_path / "toy" / "1.0.0")
    shard = root / "toy-train.tfrecord-00000-of-00002"
    assert detect_format(shard) == "rlds"
    demos = read_demos(shard)
    assert [len(demo) for demo in demos] == [6, 5] and demos[0].success_index == 4
    assert [len(demo) for demo in read_demos(root / "toy-train.tfrecord-00001-of-00002")] == [7]
    with pytest.raises(ConfigError, match="is a shard of split 'train', not 'val'"):
        read_demos(shard, split="val")


def test_demos_show_reads_a_shard_file_with_its_task(tmp_path, capsys):
    record = episode(3, 1, True, **{"steps/language_instruction": [b"open the drawer"] * 3})
    root = write_folder(tmp_path / "toy" / "1.0.0", {"toy-train.tfrecord-00000-of-00001": encode_record(record)})
    assert main(["demos", "show", str(root / "toy-train.tfrecord-00000-of-00001")]) == 0
    out = capsys.readouterr().out
    assert "open the drawer" in out and "1 demos, 3 frames" in out and "(rlds format)" in out


def test_the_dataset_name_folder_says_which_version_folder_to_pass(tmp_path):
    write_dataset(tmp_path / "toy" / "1.0.0")
    assert detect_format(tmp_path / "toy") == "rlds"
    with pytest.raises(DataError, match=r"toy: holds RLDS versions 1.0.0; pass .*toy/1.0.0$"):
        read_demos(tmp_path / "toy")


def test_a_huge_record_length_is_a_named_error_not_a_memory_error(tmp_path):
    root = write_dataset(tmp_path / "toy" / "1.0.0")
    shard = root / "toy-train.tfrecord-00001-of-00002"
    header = struct.pack("<Q", 2**62)
    shard.write_bytes(shard.read_bytes() + header + struct.pack("<I", masked_crc(header)) + b"\0" * 16)
    with pytest.raises(DataError, match=r"00001-of-00002: record 1 is cut short: its header says 4611686018427387904"):
        read_demos(root)


def test_steps_whose_images_have_two_sizes_are_named(tmp_path):
    frames = [image_bytes(frame) for frame in smooth_frames(4)]
    frames[2] = image_bytes(np.zeros((8, 10, 3), np.uint8))
    record = encode_example({"steps/observation/image": frames, "steps/reward": [0.0] * 4})
    root = write_folder(tmp_path / "toy" / "1.0.0", {"toy-train.tfrecord-00000-of-00001": encode_record(record)})
    height, width = smooth_frames(1).shape[1:3]
    with pytest.raises(DataError, match=f"episode 0: steps/observation/image of step 2 is 10x8 but step 0 is "
                                        f"{width}x{height}; all steps of an episode must have one size"):
        read_demos(root)


def test_rewards_that_do_not_match_the_steps_are_refused(tmp_path):
    record = encode_example({"steps/observation/image": [image_bytes(frame) for frame in smooth_frames(6)],
                             "steps/reward": [0.0, 1.0, 1.0]})
    root = write_folder(tmp_path / "toy" / "1.0.0", {"toy-train.tfrecord-00000-of-00001": encode_record(record)})
    with pytest.raises(DataError, match="00001 episode 0: steps/reward has 3 values for 6 steps"):
        read_demos(root)
    assert len(read_demos(root, labels="none")[0]) == 6  # labels not asked for: the rewards are not used


def test_a_shard_with_fewer_episodes_than_dataset_info_states_is_refused(tmp_path):
    """A shard cut at a record boundary passes every CRC; dataset_info.json's shard lengths show it."""
    info = {"name": "toy", "version": "1.0.0", "splits": [{"name": "train", "shardLengths": ["2"]}]}
    root = write_folder(tmp_path / "toy" / "1.0.0",
                        {"toy-train.tfrecord-00000-of-00001": encode_record(episode(3, None, False))}, info=info)
    with pytest.raises(DataError, match="00001: holds 1 episodes but dataset_info.json says 2"):
        read_demos(root)


@pytest.mark.parametrize("labels, labelled", [("reward", True), ("terminal", True), ("none", False)])
def test_each_entry_says_whether_its_episode_is_labelled_before_it_is_decoded(tmp_path, labels, labelled):
    entries = find_demos(write_dataset(tmp_path / "toy" / "1.0.0"), labels=labels)
    assert [entry.labelled for entry in entries] == [entry.load(None).labelled for entry in entries] == [labelled] * 3
