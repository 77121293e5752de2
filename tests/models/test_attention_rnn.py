"""The attention-RNN's LSTM decoder: its weights' name, and attention-RNNs saved before it had that name."""

import numpy as np
from safetensors import safe_open
from safetensors.torch import load_file, save_file

from tasksuccess.classifier import SuccessClassifier, load
from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.models import model_spec
from tasksuccess.persistence.model_folder import WEIGHTS_FILE


def saved_attention_rnn(folder):
    spec = model_spec("attention-rnn")
    config = spec.make_config(image_size=64, window=3, hidden=8, attention_dim=4)
    classifier = SuccessClassifier([spec.build(config) for _ in range(2)], "attention-rnn", Preprocessing(64),
                                   model_config=config, precision="fp32")
    classifier.save(folder)
    return classifier


def test_the_lstm_decoder_is_saved_under_its_own_name(tmp_path):
    saved_attention_rnn(tmp_path / "model")
    keys = load_file(str(tmp_path / "model" / WEIGHTS_FILE))
    assert "members.1.head.lstm_decoder.weight_ih" in keys
    assert not any(".head.decoder." in key for key in keys)


def test_an_attention_rnn_saved_when_its_lstm_decoder_was_called_decoder_still_loads(tmp_path, square_demos):
    folder = tmp_path / "model"
    classifier = saved_attention_rnn(folder)
    weights = folder / WEIGHTS_FILE
    with safe_open(str(weights), framework="pt") as file:
        metadata = file.metadata()
    state = {key.replace(".head.lstm_decoder.", ".head.decoder."): value for key, value in load_file(str(weights)).items()}
    save_file(state, str(weights), metadata=metadata)  # the keys as earlier versions wrote them
    frames = square_demos[0].frames[:6]
    loaded = load(folder, backend="torch")
    np.testing.assert_array_equal(loaded.predict_proba(frames), classifier.predict_proba(frames))
