import json

import numpy as np
import pytest

import tasksuccess as ts
from tasksuccess.ensemble import ENSEMBLE_FILE, ModelEnsemble
from tasksuccess.core.errors import ConfigError, ModelFileError


@pytest.fixture(scope="module")
def two_models():
    """A t-fcn at 64 px and a head on packaged ImageNet features at 96 px, trained on the same demos."""
    from conftest import square_demo

    demos = [square_demo(index) for index in range(4)]
    fast = dict(epochs=1, folds=2, precision="fp32", progress=False)
    timing = ts.fit("t-fcn", demos, image_size=64, width=8, **fast)
    head = ts.fit("spatial-mlp", demos, backbone_weights="efficientnet-lite0", image_size=96, **fast)
    return timing, head, demos


def test_a_mixed_model_ensemble_averages_after_calibration(two_models):
    timing, head, demos = two_models
    ensemble = ModelEnsemble([timing, head])
    frames = demos[0].frames
    networks = np.concatenate([timing.member_probabilities(frames), head.member_probabilities(frames)])
    np.testing.assert_allclose(ensemble.predict_proba(frames), networks.mean(axis=0), atol=1e-6)
    np.testing.assert_allclose(ensemble.predict_uncertainty(frames), networks.std(axis=0), atol=1e-6)
    assert len(ensemble.networks) == 4 and ensemble.preprocessing.image_size == 96
    assert "t-fcn" in ensemble.display_name and "efficientnet-lite0" in ensemble.display_name


def test_a_mixed_model_ensemble_saves_loads_and_streams(tmp_path, two_models):
    timing, head, demos = two_models
    ensemble = ModelEnsemble([timing, head], threshold=0.4, decoder="filter")
    ensemble.save(tmp_path / "ensemble")
    loaded = ts.load(tmp_path / "ensemble")
    assert isinstance(loaded, ModelEnsemble) and loaded.threshold == 0.4 and loaded.decoder == "filter"
    frames = demos[1].frames
    expected = ensemble.predict_proba(frames)
    np.testing.assert_allclose(loaded.predict_proba(frames), expected, atol=1e-6)
    stream = loaded.stream()
    stream.reset()
    streamed = [stream.update(frame) for frame in frames]
    np.testing.assert_allclose(streamed, expected, atol=1e-5)
    assert stream.success == (streamed[-1] >= 0.4) and stream.uncertainty >= 0
    report = ts.evaluate(loaded, demos[:2], progress=False)
    assert report.pooled["n_frames"] == sum(len(demo) for demo in demos[:2])
    with pytest.raises(Exception, match="already holds a model"):
        ensemble.save(tmp_path / "ensemble")


def test_a_broken_ensemble_folder_is_refused_by_name(tmp_path, two_models):
    timing, head, _ = two_models
    ModelEnsemble([timing, head]).save(tmp_path / "ensemble")
    description = tmp_path / "ensemble" / ENSEMBLE_FILE
    data = json.loads(description.read_text())
    description.write_text(json.dumps({**data, "members": ["../elsewhere"]}))
    with pytest.raises(ModelFileError, match=r"ensemble.json: classifier '../elsewhere' is not a folder inside"):
        ts.load(tmp_path / "ensemble")
    description.write_text("{")
    with pytest.raises(ModelFileError, match="ensemble.json: not valid JSON"):
        ts.load(tmp_path / "ensemble")
    description.write_text("{}")
    with pytest.raises(ModelFileError, match="ensemble.json: not an ensemble description"):
        ts.load(tmp_path / "ensemble")


def test_an_ensemble_needs_two_classifiers(two_models):
    with pytest.raises(ConfigError, match="at least two classifiers"):
        ModelEnsemble([two_models[0]])


def test_the_command_line_combines_saved_models_and_predicts_with_them(tmp_path, capsys, two_models):
    from tasksuccess.cli import main
    from tasksuccess.demos import write_demos

    timing, head, demos = two_models
    timing.save(tmp_path / "timing")
    head.save(tmp_path / "head")
    assert main(["ensemble", str(tmp_path / "timing"), str(tmp_path / "head"), "--out", str(tmp_path / "both")]) == 0
    assert "4 networks" in capsys.readouterr().out
    write_demos(demos[:1], tmp_path / "data")
    assert main(["predict", str(tmp_path / "both"), str(tmp_path / "data" / demos[0].name), "--out",
                 str(tmp_path / "p.csv")]) == 0
    rows = (tmp_path / "p.csv").read_text().splitlines()
    assert rows[0].startswith("frame,time_s,p_success") and len(rows) == len(demos[0]) + 1
    assert main(["export", str(tmp_path / "both"), "--out", str(tmp_path / "both.onnx")]) == 1
    assert "exported classifier by classifier" in capsys.readouterr().err


def test_an_ensemble_adapts_member_by_member(two_models):
    from conftest import square_demo

    timing, head, demos = two_models
    target = [square_demo(index, seed=5).without_labels() for index in range(2)]
    adapted = ts.adapt_to_target(ModelEnsemble([timing, head]), target)
    assert isinstance(adapted, ModelEnsemble) and len(adapted.classifiers) == 2
    assert adapted.classifiers[0].training["batch_norm_statistics"] == "target frames (AdaBN)"
    assert timing.decoder == "frame" and adapted.classifiers[0].decoder == "filter"  # decoder="auto", now with target demos
    assert adapted.classifiers[0] is not timing  # the originals are left as they were


def test_an_ensemble_saved_in_format_1_loads_in_todays_words(tmp_path, two_models):
    timing, head, demos = two_models
    ModelEnsemble([timing, head], threshold=0.4).save(tmp_path / "ensemble")
    description = tmp_path / "ensemble" / ENSEMBLE_FILE
    data = json.loads(description.read_text())
    data["format"], data["decode"] = 1, data.pop("decoder")
    description.write_text(json.dumps(data))
    loaded = ts.load(tmp_path / "ensemble")
    assert loaded.decoder == "frame" and loaded.threshold == 0.4
