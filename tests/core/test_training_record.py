"""The typed training record: read from every model.json shape saved so far, written back as it was read.

tests/saved_models/ holds model folders and model.json files written by earlier code: `fcn-today*` by the code
just before the record existed (a plain fit, a fit with target demos and decoder="evidence", and the plain one
adapted to target demos), `fcn-format-3*` by the commit that introduced model format 3 (2f3a4b1), the oldest
format that loads: no bf16 check, no cameras or reading options, no memory estimate.
"""

import copy
import json
import pickle
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from helpers.demos import square_demo
from tasksuccess import adapt_to_target, fit
from tasksuccess.classifier import SuccessClassifier, load
from tasksuccess.ensemble import ModelEnsemble
from tasksuccess.core.errors import ConfigError
from tasksuccess.models import build_network
from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.core.training_record import Bf16Check, DataSummary, OutOfFold, ThresholdChoice, TrainingRecord

SAVED = Path(__file__).parent.parent / "saved_models"
MODEL_JSONS = sorted(SAVED.glob("*.json")) + sorted(SAVED.glob("*/model.json"))


def training_of(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))["training"]


def text(training: dict) -> str:
    return json.dumps(training, indent=2, default=lambda value: np.asarray(value).tolist())


@pytest.mark.parametrize("path", MODEL_JSONS, ids=lambda path: str(path.relative_to(SAVED)))
def test_every_saved_shape_reads_and_writes_back_byte_for_byte(path):
    training = training_of(path)
    record = TrainingRecord.from_dict(training)
    assert text(record.to_dict()) == text(training)
    again = TrainingRecord.from_dict(json.loads(text(copy.deepcopy(pickle.loads(pickle.dumps(record))).to_dict())))
    assert text(again.to_dict()) == text(training)


@pytest.mark.parametrize("path", MODEL_JSONS, ids=lambda path: str(path.relative_to(SAVED)))
def test_the_named_attributes_are_the_saved_values(path):
    training = training_of(path)
    record = TrainingRecord.from_dict(training)
    data = training["data"]
    assert isinstance(record.data, DataSummary)
    assert (record.data.success_fraction, record.data.names, record.data.demos) == (
        data["success_fraction"], data["names"], data["demos"])
    assert (record.data.cameras, record.data.reading) == (data.get("cameras"), data.get("reading"))
    assert isinstance(record.out_of_fold, OutOfFold)
    assert record.out_of_fold.logits == training["out_of_fold"]["logits"]
    assert record.out_of_fold.demos == training["out_of_fold"]["demos"]
    assert record.out_of_fold.roc_auc == training["out_of_fold"]["roc_auc"]
    assert (record.seconds, record.image_passes, record.time_per_image, record.best_epoch) == (
        training["seconds"], training["image_passes"], training["time_per_image"], training["best_epoch"])
    assert record.config == training["config"] and record.validation.mode == training["validation"]["mode"]
    assert isinstance(record.threshold, ThresholdChoice)
    assert (record.threshold.rule, record.threshold.value) == (training["threshold"]["rule"], training["threshold"]["value"])
    assert {name: choice.value for name, choice in record.thresholds.items()} == {
        name: choice["value"] for name, choice in training["thresholds"].items()}
    assert record.batch_norm_statistics == training["batch_norm_statistics"]
    assert record.calibration == training["calibration"]
    assert record.decoder_choice == training.get("decoder_choice")
    assert record.target_agreement == training.get("target_agreement")
    target = training.get("target_data")
    assert (record.target_data.names if record.target_data else None) == (target["names"] if target else None)
    check = training.get("bf16_check")
    assert record.bf16_decision_agreement == (check.get("decision_agreement") if check else None)
    assert record.extra["history"] == training["history"] and record.extra["class_counts"] == training["class_counts"]


def test_todays_saved_model_loads_with_its_record_and_saves_it_back_unchanged(tmp_path):
    saved = training_of(SAVED / "fcn-today" / "model.json")
    classifier = load(SAVED / "fcn-today", backend="torch")
    assert isinstance(classifier.training, TrainingRecord)
    assert classifier.training.data.cameras == ["main"] and classifier.training.data.success_fraction == 0.25
    assert classifier.training.threshold.value == pytest.approx(classifier.threshold)
    assert classifier.training.bf16_check == Bf16Check(checked=False, reason=saved["bf16_check"]["reason"])
    assert classifier.inference_dtype is None  # bf16 never measured to keep the decisions: fp32
    assert text(classifier.describe()["training"]) == text(saved)
    classifier.save(tmp_path / "again")
    assert text(training_of(tmp_path / "again" / "model.json")) == text(saved)


def test_a_format_3_model_loads_and_adapts_from_its_record(tmp_path):
    """Its record lacks what later versions added (cameras, reading, bf16 check), and its config is upgraded."""
    classifier = load(SAVED / "fcn-format-3", backend="torch")
    record = classifier.training
    assert record.data.cameras is None and record.data.reading is None and record.bf16_check is None
    assert record.config["decoder"] == "auto" and record.config["threshold_rule"] == "auto"
    assert classifier.inference_dtype is None and classifier.display_name == "fcn"
    target = [square_demo(10 + index).without_labels() for index in range(2)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the members disagree on many of these target frames
        adapted = adapt_to_target(classifier, target)
    assert adapted.training.target_data.names == ["demo_010", "demo_011"]
    assert adapted.training.batch_norm_statistics == "target frames (AdaBN)"
    assert adapted.training.threshold.rule == adapted.training.thresholds[adapted.decoder].rule
    assert "target_agreement" in adapted.training and "target_agreement" not in record  # two fold members
    adapted.save(tmp_path / "adapted")
    assert load(tmp_path / "adapted").training.target_data.demos == 2


def test_a_model_json_without_a_training_record_loads_with_an_empty_one(tmp_path):
    shutil.copytree(SAVED / "fcn-today", tmp_path / "model")
    path = tmp_path / "model" / "model.json"
    description = json.loads(path.read_text())
    del description["training"]
    path.write_text(json.dumps(description))
    classifier = load(tmp_path / "model", backend="torch")
    assert classifier.training.to_dict() == {} and classifier.describe()["training"] == {}
    assert classifier.training.data.cameras is None and classifier.training.out_of_fold is None
    with pytest.raises(ConfigError, match="no training success share"):
        adapt_to_target(classifier, [square_demo(10).without_labels()])


NEWER_KEYS = {"threads", "validate_every"}  # options and record keys added after the saved files were made


def key_structure(value):
    """The keys of every JSON object in `value`, in order, nested as they are; the values themselves left out, and the
    keys newer than the saved files too."""
    if isinstance(value, dict):
        return [(key, key_structure(item) if key != "bf16_check" else None) for key, item in value.items()
                if key not in NEWER_KEYS]
    if isinstance(value, list):
        return [key_structure(item) for item in value if isinstance(item, (dict, list))]
    return None


def test_fit_and_adapt_write_the_record_in_the_shape_saved_before_it_existed():
    """The saved `fcn-today*` files were made by these very calls with the code before the record (the bf16 check's
    own keys depend on the CPU, so only its place is compared)."""
    train = [square_demo(index, frames=12) for index in range(3)]
    target = [square_demo(10 + index, frames=12, seed=1).without_labels() for index in range(2)]
    options = {"image_size": 64, "width": 4, "epochs": 1, "folds": 2, "seed": 0, "progress": False}
    plain = fit("fcn", train, **options)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the two members disagree on many target frames
        with_target = fit("fcn", train, target=target, decoder="evidence", **options)
        adapted = adapt_to_target(plain, target)
    for classifier, saved in ((plain, SAVED / "fcn-today" / "model.json"), (with_target, SAVED / "fcn-today-target.json"),
                              (adapted, SAVED / "fcn-today-adapted.json")):
        written = json.loads(text(classifier.describe()["training"]))
        assert key_structure(written) == key_structure(training_of(saved)), saved.name


def test_missing_keys_and_values_a_field_cannot_hold_are_kept_as_they_were():
    assert TrainingRecord.from_dict({}).to_dict() == {} and TrainingRecord().to_dict() == {}
    odd = {"note": "x", "data": None, "threshold": 0.5, "thresholds": {"frame": 0.5}, "config": None, "seconds": 3.0}
    record = TrainingRecord.from_dict(odd)
    assert json.dumps(record.to_dict()) == json.dumps(odd)
    assert record.data == DataSummary() and record.threshold is None and record.thresholds == {} and record.config == {}
    assert record.seconds == 3.0 and record.extra["note"] == "x"
    record.threshold = ThresholdChoice(rule="fixed", value=0.4)  # a field given a value again writes its own
    assert record.to_dict()["threshold"] == {"rule": "fixed", "value": 0.4} and list(record.to_dict())[2] == "threshold"


def test_keys_keep_the_order_they_were_first_given_a_value_as_the_dict_did():
    record = TrainingRecord.from_dict({"config": {"seed": 0}, "target_data": None, "history": []})
    record.bf16_check = Bf16Check(checked=False, reason="no fast bf16")
    record.update(memory={"frames": 3})
    record.target_agreement = {"unsure": False}
    record.target_data = DataSummary(demos=1, frames=4, names=["a"])
    assert list(record.to_dict()) == ["config", "target_data", "history", "bf16_check", "memory", "target_agreement"]
    assert record.to_dict()["target_data"] == {"demos": 1, "frames": 4, "names": ["a"]}
    assert record.to_dict()["bf16_check"] == {"checked": False, "reason": "no fast bf16"}


def test_code_written_against_the_dict_still_reads_and_writes_it():
    record = TrainingRecord.from_dict(training_of(SAVED / "fcn-today" / "model.json"))
    assert record["data"]["success_fraction"] == 0.25 and record["out_of_fold"]["demos"] == record.out_of_fold.demos
    assert record.get("target_agreement") is None and "memory" in record and "target_agreement" not in record
    record["bf16_check"] = {"checked": True, "decision_agreement": 0.5}
    assert record.bf16_decision_agreement == 0.5 and record.bf16_check.checked is True
    record["out_of_fold"] = {"logits": [0.0], "labels": [True], "demos": [0]}
    assert record.out_of_fold.labels == [True] and record.out_of_fold.roc_auc is None
    with pytest.raises(KeyError):
        record["decoder_choice"]


def test_an_ensembles_record_is_its_members_together():
    members = [SuccessClassifier(build_network("fcn"), "fcn", Preprocessing(64),
                                 training={"seconds": seconds, "image_passes": 10, "data": {"cameras": ["left"]}})
               for seconds in (2.0, 3.0)]
    record = ModelEnsemble(members).training
    assert isinstance(record, TrainingRecord)
    assert (record.seconds, record.image_passes, record.data.cameras) == (5.0, 20, ["left"])
    assert record.extra["members"] == ["fcn", "fcn"]
