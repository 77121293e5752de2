import json

import numpy as np
import pytest

from tasksuccess.classifier import CONFIG_FILE, WEIGHTS_FILE, SuccessClassifier, load
from tasksuccess.errors import DataError, ModelFileError
from tasksuccess.models import build_network
from tasksuccess.preprocessing import Preprocessing


@pytest.fixture
def classifier():
    return SuccessClassifier(build_network("t-fcn"), "t-fcn", Preprocessing(64), threshold=0.4, training={"note": "x"})


def test_save_then_load_gives_identical_probabilities(tmp_path, classifier, square_demos):
    frames = square_demos[0].frames
    before = classifier.predict_proba(frames)
    classifier.save(tmp_path / "model")
    loaded = load(tmp_path / "model")
    np.testing.assert_array_equal(before, loaded.predict_proba(frames))
    assert (loaded.model_name, loaded.threshold, loaded.preprocessing.image_size) == ("t-fcn", 0.4, 64)


def test_model_json_is_readable_and_complete(tmp_path, classifier):
    classifier.save(tmp_path / "model")
    description = json.loads((tmp_path / "model" / CONFIG_FILE).read_text())
    for key in ("format_version", "package_version", "model_name", "preprocessing", "threshold", "training", "parameters"):
        assert key in description


def test_predict_applies_the_threshold(classifier, square_demos):
    frames = square_demos[0].frames
    np.testing.assert_array_equal(classifier.predict(frames), classifier.predict_proba(frames) >= 0.4)


def test_predict_proba_accepts_one_frame_and_any_frame_size(classifier):
    assert classifier.predict_proba(np.zeros((50, 70, 3), np.uint8)).shape == (1,)
    assert classifier.predict_proba(np.zeros((3, 240, 320, 3), np.uint8)).shape == (3,)


def test_float_frames_are_refused_with_a_hint(classifier):
    with pytest.raises(DataError, match="multiply by 255"):
        classifier.predict_proba(np.zeros((2, 64, 64, 3), np.float32))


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
    with pytest.raises(ModelFileError, match="do not fit a fcn network"):
        load(tmp_path / "model")


def test_corrupt_weights_file_is_named(tmp_path, classifier):
    classifier.save(tmp_path / "model")
    (tmp_path / "model" / WEIGHTS_FILE).write_bytes(b"garbage")
    with pytest.raises(ModelFileError, match=WEIGHTS_FILE):
        load(tmp_path / "model")
