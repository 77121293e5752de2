import json
from pathlib import Path

import numpy as np
import pytest
import torch

from tasksuccess.classifier import SuccessClassifier, load
from tasksuccess.decision import TemporalFilter
from tasksuccess.core.errors import ConfigError, DataError, ModelFileError
from tasksuccess.evaluation import evaluate
from tasksuccess.persistence.model_folder import CONFIG_FILE, WEIGHTS_FILE
from tasksuccess.models import build_network, model_names, model_spec
from tasksuccess.core.safe_outputs import MANIFEST
from tasksuccess.core.preprocessing import Preprocessing


@pytest.fixture
def classifier():
    return SuccessClassifier(build_network("t-fcn"), "t-fcn", Preprocessing(64), threshold=0.4, training={"note": "x"})


def test_save_then_load_gives_identical_probabilities(tmp_path, classifier, square_demos):
    frames = square_demos[0].frames
    before = classifier.predict_proba(frames)
    classifier.save(tmp_path / "model")
    loaded = load(tmp_path / "model", backend="torch")  # the same weights in the same backend: bit for bit
    np.testing.assert_array_equal(before, loaded.predict_proba(frames))
    assert (loaded.model_name, loaded.threshold, loaded.preprocessing.image_size) == ("t-fcn", 0.4, 64)


def test_model_json_is_readable_and_complete(tmp_path, classifier):
    classifier.save(tmp_path / "model")
    description = json.loads((tmp_path / "model" / CONFIG_FILE).read_text())
    for key in ("format_version", "package_version", "model_name", "preprocessing", "threshold", "training", "parameters"):
        assert key in description


@pytest.mark.parametrize("folder", ["fcn-today", "fcn-format-3"])
def test_a_saved_temporal_filter_of_an_older_format_loads_as_the_filter_decoders_state_and_saves_back(tmp_path, folder,
                                                                                                     square_demos):
    saved = Path(__file__).parents[1] / "saved_models" / folder
    written = json.loads((saved / CONFIG_FILE).read_text())["temporal_filter"]
    loaded = load(saved, backend="torch")
    assert loaded.decoder_states == {"filter": TemporalFilter.from_dict(written)}
    loaded.save(tmp_path / "again")
    again = json.loads((tmp_path / "again" / CONFIG_FILE).read_text())
    assert again["decoder_states"] == {"filter": written} and "temporal_filter" not in again
    frames = square_demos[0].frames
    np.testing.assert_array_equal(load(tmp_path / "again", backend="torch").predict_proba(frames, decoder="filter"),
                                  loaded.predict_proba(frames, decoder="filter"))


def test_predict_applies_the_threshold(classifier, square_demos):
    frames = square_demos[0].frames
    np.testing.assert_array_equal(classifier.predict(frames), classifier.predict_proba(frames) >= 0.4)


def test_predict_proba_accepts_one_frame_and_any_frame_size(classifier):
    assert classifier.predict_proba(np.zeros((50, 70, 3), np.uint8)).shape == (1,)
    assert classifier.predict_proba(np.zeros((3, 240, 320, 3), np.uint8)).shape == (3,)


def test_a_list_of_frames_of_two_sizes_is_one_clear_error(classifier):
    frames = [np.zeros((64, 64, 3), np.uint8), np.zeros((48, 64, 3), np.uint8)]
    with pytest.raises(DataError, match=r"frame 0 is \(64, 64, 3\), frame 1 is \(48, 64, 3\)"):
        classifier.predict_proba(frames)


def test_float_frames_are_refused_with_a_hint(classifier):
    with pytest.raises(DataError, match="multiply by 255"):
        classifier.predict_proba(np.zeros((2, 64, 64, 3), np.float32))


@pytest.mark.parametrize("shape, named", [
    ((0, 0, 3), r"at least 1 x 1 pixels, got shape \(0, 0, 3\)"),
    ((2, 64, 0, 3), r"at least 1 x 1 pixels, got shape \(2, 64, 0, 3\)"),
    ((64, 64), r"H x W x 3 .* got shape \(64, 64\) \(grayscale"),
    ((3, 64, 64), r"H x W x 3 .* got shape \(3, 64, 64\) \(channels first"),
    ((2, 3, 64, 64), r"H x W x 3 .* got shape \(2, 3, 64, 64\) \(channels first"),
])
def test_a_frame_of_another_shape_is_refused_naming_its_shape_in_predict_proba_and_the_stream(classifier, shape,
                                                                                             named):
    frames = np.zeros(shape, np.uint8)
    with pytest.raises(DataError, match=named):
        classifier.predict_proba(frames)
    if len(shape) < 4:
        with pytest.raises(DataError, match=named):
            classifier.stream().update(frames)


def test_an_rgba_frame_is_scored_as_its_rgb(classifier, square_demos):
    rgb = square_demos[0].frames[:4]
    rgba = np.concatenate([rgb, np.full((*rgb.shape[:3], 1), 7, np.uint8)], axis=-1)
    np.testing.assert_array_equal(classifier.predict_proba(rgba), classifier.predict_proba(rgb))
    assert classifier.stream().update(rgba[0]) == classifier.stream().update(rgb[0])


def test_loading_a_folder_without_a_model_is_refused(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(ModelFileError, match="holds no saved model"):
        load(tmp_path / "empty")
    with pytest.raises(ModelFileError, match="no such model folder"):
        load(tmp_path / "missing")


def test_loading_a_model_of_another_format_version_is_refused(tmp_path, classifier):
    classifier.save(tmp_path / "model")
    path = tmp_path / "model" / CONFIG_FILE
    description = json.loads(path.read_text())
    description["format_version"], description["package_version"] = 99, "9.0.0"
    path.write_text(json.dumps(description))
    with pytest.raises(ModelFileError, match="format 99 by tasksuccess 9.0.0"):
        load(tmp_path / "model")


def test_weights_that_do_not_fit_the_network_are_refused(tmp_path, classifier):
    classifier.save(tmp_path / "model")
    path = tmp_path / "model" / CONFIG_FILE
    description = json.loads(path.read_text())
    description["model_name"] = "fcn"
    path.write_text(json.dumps(description))
    with pytest.raises(ModelFileError, match="model_config: fcn has no option.*timing_weight"):
        load(tmp_path / "model")


def test_corrupt_weights_file_is_named(tmp_path, classifier):
    classifier.save(tmp_path / "model")
    (tmp_path / "model" / WEIGHTS_FILE).write_bytes(b"garbage")
    with pytest.raises(ModelFileError, match=WEIGHTS_FILE):
        load(tmp_path / "model")


@pytest.fixture
def ensemble():
    from tasksuccess.decision import Calibration, TemporalFilter

    networks = []
    for seed in range(3):
        torch.manual_seed(seed)
        networks.append(build_network("fcn"))
    return SuccessClassifier(networks, "fcn", Preprocessing(64), thresholds={"frame": 0.45, "filter": 0.6},
                             calibration=Calibration("platt", 0.8, -0.3),
                             decoder_states={"filter": TemporalFilter(0.05, 0.001, 0.001, 0.25)}, decoder="filter")


def test_an_ensemble_saves_and_loads_as_one_folder(tmp_path, ensemble, square_demos):
    frames = square_demos[1].frames
    ensemble.save(tmp_path / "model")
    loaded = load(tmp_path / "model", backend="torch")
    assert len(loaded.networks) == 3 and loaded.decoder == "filter" and loaded.thresholds == ensemble.thresholds
    assert loaded.calibration == ensemble.calibration and loaded.decoder_states == ensemble.decoder_states
    np.testing.assert_array_equal(loaded.predict_proba(frames), ensemble.predict_proba(frames))
    np.testing.assert_array_equal(loaded.predict_uncertainty(frames), ensemble.predict_uncertainty(frames))
    assert ensemble.predict_uncertainty(frames).max() > 0
    assert sorted(path.name for path in (tmp_path / "model").iterdir()) == [MANIFEST, CONFIG_FILE, WEIGHTS_FILE]


def test_ensemble_probability_is_the_members_mean_of_calibrated_probabilities(ensemble, square_demos):
    frames = square_demos[0].frames
    members = ensemble.member_probabilities(frames)
    np.testing.assert_allclose(ensemble.predict_proba(frames, decoder="frame"), members.mean(axis=0), rtol=1e-6)
    np.testing.assert_allclose(ensemble.predict_uncertainty(frames), members.std(axis=0), rtol=1e-5)
    filtered = ensemble.decoder_states["filter"].filter(members.mean(axis=0))
    np.testing.assert_allclose(ensemble.predict_proba(frames), filtered, rtol=1e-6)
    np.testing.assert_array_equal(ensemble.predict(frames), ensemble.predict_proba(frames) >= 0.6)


@pytest.mark.parametrize("decoder", ["frame", "filter"])
def test_streaming_gives_the_numbers_of_the_whole_episode(ensemble, square_demos, decoder):
    ensemble.decoder = decoder
    stream = ensemble.stream()
    for demo in square_demos[:2]:  # reset() starts a new episode
        stream.reset()
        live = [stream.update(frame) for frame in demo.frames]
        np.testing.assert_allclose(live, ensemble.predict_proba(demo.frames), rtol=1e-5, atol=1e-7)
        assert stream.uncertainty == pytest.approx(float(ensemble.predict_uncertainty(demo.frames)[-1]), abs=1e-6)
        assert stream.success == bool(live[-1] >= ensemble.threshold)


def test_a_saved_model_with_a_broken_decision_part_is_refused(tmp_path, ensemble):
    ensemble.save(tmp_path / "model")
    path = tmp_path / "model" / CONFIG_FILE
    description = json.loads(path.read_text())
    description["calibration"]["scale"] = -2
    path.write_text(json.dumps(description))
    with pytest.raises(ModelFileError, match="calibration scale"):
        load(tmp_path / "model")


def test_a_network_with_nan_weights_is_neither_used_nor_saved(tmp_path, classifier, square_demos):
    with torch.no_grad():
        next(classifier.network.parameters()).fill_(float("nan"))
    with pytest.raises(ModelFileError, match="NaN or infinite outputs"):
        classifier.predict_proba(square_demos[0].frames)
    with pytest.raises(ModelFileError, match="not saved: weight .* holds NaN"):
        classifier.save(tmp_path / "model")
    assert not (tmp_path / "model").exists()


SMALL = {"nasnet": {"backbone": "resnet10t"}, "spatial-mlp": {"cameras": "main"}}  # small backbones keep the test fast


@pytest.mark.parametrize("name", model_names())
def test_every_registered_model_saves_loads_and_streams_as_it_predicts(tmp_path, name, square_demos):
    spec = model_spec(name)
    config = spec.make_config(image_size=64, **SMALL.get(name, {}))
    classifier = SuccessClassifier([spec.build(config), spec.build(config)], name, Preprocessing(64), model_config=config)
    frames = square_demos[0].frames
    classifier.save(tmp_path / name)
    loaded = load(tmp_path / name, backend="torch")
    assert loaded.model_config == config and json.loads((tmp_path / name / CONFIG_FILE).read_text())["model_config"]
    np.testing.assert_array_equal(loaded.predict_proba(frames), classifier.predict_proba(frames))
    stream = loaded.stream()
    streamed = [stream.update(frame) for frame in frames]
    np.testing.assert_allclose(streamed, loaded.predict_proba(frames), atol=1e-6)
    by_default = load(tmp_path / name)  # backend "auto": OpenVINO where it serves the model
    np.testing.assert_allclose(by_default.predict_proba(frames), classifier.predict_proba(frames), atol=1e-4)


@pytest.mark.parametrize("name", [name for name in model_names() if hasattr(model_spec(name).config, "width")])
def test_a_model_option_is_saved_and_rebuilds_the_same_network(tmp_path, name, square_demos):
    narrow = model_spec(name).make_config(image_size=64, width=8)
    classifier = SuccessClassifier(build_network(name, config=narrow), name, Preprocessing(64), model_config=narrow)
    classifier.save(tmp_path / "narrow")
    loaded = load(tmp_path / "narrow", backend="torch")
    assert loaded.model_config.width == 8
    count = sum(parameter.numel() for parameter in loaded.network.parameters())
    assert count == sum(parameter.numel() for parameter in classifier.network.parameters())
    assert count < sum(parameter.numel() for parameter in build_network(name, 64).parameters())
    np.testing.assert_array_equal(loaded.predict_proba(square_demos[0].frames), classifier.predict_proba(square_demos[0].frames))


def test_a_sequence_model_reads_the_window_it_was_saved_with(tmp_path, square_demos):
    short = model_spec("transformer").make_config(image_size=64, width=8, window=3, layers=1)
    classifier = SuccessClassifier(build_network("transformer", config=short), "transformer", Preprocessing(64),
                                   model_config=short)
    classifier.save(tmp_path / "short")
    loaded = load(tmp_path / "short")
    assert loaded.model_config.window == 3 and len(loaded.network.head.blocks) == 1
    frames = square_demos[0].frames
    probabilities = loaded.predict_proba(frames)
    # the prediction for frame 10 depends on frames 8..10 only
    changed = frames.copy()
    changed[:8] = 255 - changed[:8]
    assert loaded.predict_proba(changed)[10:] == pytest.approx(probabilities[10:], abs=1e-6)
    assert not np.allclose(loaded.predict_proba(changed)[:8], probabilities[:8])
    stream = loaded.stream()
    [stream.update(frame) for frame in frames]
    assert len(stream.history[0]) == 3


def test_a_model_saved_before_a_decoder_existed_loads_and_says_it_has_no_threshold_for_it(tmp_path, square_demos):
    classifier = SuccessClassifier(build_network("t-fcn"), "t-fcn", Preprocessing(64), threshold=0.4,
                                   decoder_states={"filter": TemporalFilter(0.05, 0.001, 0.001, 0.25)})
    classifier.save(tmp_path / "model")
    path = tmp_path / "model" / CONFIG_FILE
    description = json.loads(path.read_text())
    assert classifier.decoder == "frame" and set(description["thresholds"]) == {"frame", "filter"}
    del description["thresholds"]["filter"]
    path.write_text(json.dumps(description))
    loaded = load(tmp_path / "model")
    assert loaded.threshold == classifier.threshold
    with pytest.raises(ConfigError, match="no threshold for decoder 'filter'"):
        loaded.predict(square_demos[0].frames, decoder="filter")
    report = evaluate(loaded, square_demos[:1], progress=False)
    assert set(report.decoders) == {"frame"}


def test_a_model_saved_in_format_4_loads_with_its_decode_read_as_decoder(tmp_path, square_demos):
    classifier = SuccessClassifier(build_network("t-fcn"), "t-fcn", Preprocessing(64), threshold=0.4, decoder="filter",
                                   decoder_states={"filter": TemporalFilter(0.05, 0.001, 0.001, 0.25)},
                                   training={"config": {"threshold_rule": "auto", "decoder": "auto"}})
    classifier.save(tmp_path / "model")
    path = tmp_path / "model" / CONFIG_FILE
    description = json.loads(path.read_text())
    description["format_version"], description["decode"] = 4, description.pop("decoder")
    description["temporal_filter"] = description.pop("decoder_states")["filter"]  # formats 3 to 5 kept it so
    description["training"]["config"] = {"threshold_rule": "auto", "decode": "auto"}
    path.write_text(json.dumps(description))
    loaded = load(tmp_path / "model", backend="torch")
    assert loaded.decoder == "filter" and loaded.training["config"] == {"threshold_rule": "auto", "decoder": "auto"}
    frames = square_demos[0].frames
    np.testing.assert_array_equal(loaded.predict_proba(frames), classifier.predict_proba(frames))


def test_a_model_saved_in_format_3_before_the_trunk_option_loads_in_todays_words(tmp_path, square_demos):
    """model.json of format 3 from before `trunk` existed: a t-fcn then had the paper's trunk, today's default aside,
    and its training config said `threshold` for what is now `threshold_rule`."""
    spec = model_spec("t-fcn")
    assert spec.make_config().trunk == "efficientnet-lite0" and model_spec("t-fcn-adda").make_config().trunk == "paper"
    config = spec.make_config(image_size=64, width=4, trunk="paper")
    torch.manual_seed(0)
    classifier = SuccessClassifier(spec.build(config), "t-fcn", Preprocessing(64), model_config=config, precision="fp32")
    classifier.save(tmp_path / "model")
    path = tmp_path / "model" / CONFIG_FILE
    description = json.loads(path.read_text())
    del description["model_config"]["trunk"]
    description["format_version"], description["training"]["config"] = 3, {"threshold": "auto", "decode": "auto"}
    description["decode"] = description.pop("decoder")
    path.write_text(json.dumps(description))
    loaded = load(tmp_path / "model", backend="torch")
    assert loaded.model_config.trunk == "paper" and loaded.training["config"] == {"threshold_rule": "auto", "decoder": "auto"}
    assert loaded.decoder == classifier.decoder
    frames = square_demos[0].frames
    np.testing.assert_array_equal(loaded.predict_proba(frames), classifier.predict_proba(frames))


def test_fit_keeps_training_frames_for_int8_and_they_survive_save_and_load(tmp_path, square_demos):
    from tasksuccess.persistence.model_folder import QUANTISATION_FILE
    from tasksuccess.training import fit

    trained = fit("fcn", square_demos[:3], image_size=64, width=4, epochs=1, folds=2, seed=0, progress=False)
    kept = trained.quantisation_frames
    assert kept.dtype == torch.uint8 and kept.shape[1:] == (3, 64, 64) and len(kept) == 64
    trained.save(tmp_path / "model")
    assert torch.equal(load(tmp_path / "model", backend="torch").quantisation_frames, kept)
    (tmp_path / "model" / QUANTISATION_FILE).unlink()
    assert load(tmp_path / "model", backend="torch").quantisation_frames is None, "older folders have none"
    np.save(tmp_path / "model" / QUANTISATION_FILE, np.zeros((4, 3, 16, 16), dtype=np.uint8))
    with pytest.raises(ModelFileError, match=r"quantisation_frames.npy: holds uint8 frames of shape \(4, 3, 16, 16\)"):
        load(tmp_path / "model", backend="torch")
    (tmp_path / "model" / QUANTISATION_FILE).write_bytes(b"not an array")
    with pytest.raises(ModelFileError, match="quantisation_frames.npy: not a readable .npy file"):
        load(tmp_path / "model", backend="torch")


def test_predict_uncertain_marks_the_frames_on_which_the_members_decide_differently(ensemble, square_demos):
    frames = square_demos[0].frames
    members = ensemble.member_probabilities(frames)
    ensemble.thresholds["frame"] = float(np.median(members.min(axis=0)))  # all members above it on half the frames
    decisions = members >= ensemble.thresholds["frame"]
    expected = decisions.any(axis=0) & ~decisions.all(axis=0)
    assert expected.any() and not expected.all()
    np.testing.assert_array_equal(ensemble.predict_uncertain(frames, decoder="frame"), expected)
    assert ensemble.predict_uncertain(frames).shape == (len(frames),)
    scored = ensemble.predict_episode(frames, decoder="frame")  # one pass gives what the three calls give
    np.testing.assert_array_equal(scored.uncertain, expected)
    np.testing.assert_array_equal(scored.probability, ensemble.predict_proba(frames, decoder="frame"))
    np.testing.assert_array_equal(scored.spread, ensemble.predict_uncertainty(frames))


def test_one_network_is_never_uncertain(classifier, square_demos):
    assert not classifier.predict_uncertain(square_demos[0].frames).any()
