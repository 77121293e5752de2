"""ONNX export and the ONNX Runtime backend give PyTorch's numbers; bf16 inference keeps fp32's decisions."""

import json

import numpy as np
import pytest
from helpers.demos import square_demo

from tasksuccess.classifier import SuccessClassifier, load
from tasksuccess.core.errors import ConfigError, DataError
from tasksuccess.core.hardware import cpu_has_fast_bf16
from tasksuccess.models import model_spec
from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.core.training_record import Bf16Check
from tasksuccess.training import fit

onnxruntime = pytest.importorskip("onnxruntime")
onnx = pytest.importorskip("onnx")


@pytest.fixture(scope="module", params=["fcn", "t-fcn"])
def trained(request, tmp_path_factory):
    demos = [square_demo(index) for index in range(5)]
    classifier = fit(request.param, demos, image_size=64, width=8, epochs=2, seed=0, progress=False)
    folder = tmp_path_factory.mktemp(request.param) / "model"
    classifier.save(folder)
    return classifier, folder, demos


def test_the_onnx_file_gives_pytorchs_probabilities_at_any_batch_size(trained, tmp_path):
    classifier, _, demos = trained
    classifier.precision = "fp32"
    path = classifier.export_onnx(tmp_path / "model.onnx")
    session = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    for frames in (demos[0].frames[:1], demos[1].frames):
        images = Preprocessing.scale(classifier.preprocessing.resize(frames)).numpy()
        outputs = dict(zip([output.name for output in session.get_outputs()], session.run(None, {"images": images})))
        assert outputs["member_logits"].shape == (len(classifier.networks), len(frames), 2)
        np.testing.assert_allclose(outputs["success_probability"], classifier.predict_proba(frames, decoder="frame"),
                                   atol=1e-4)
        if classifier.has_progress:  # t-fcn's timing path, from the same pass
            assert outputs["member_timing"].shape == (len(classifier.networks), len(frames))
            np.testing.assert_allclose(np.clip(outputs["member_timing"].mean(axis=0), 0.0, 1.0),
                                       classifier.predict_progress(frames), atol=1e-4)
        else:
            assert "member_timing" not in outputs
    metadata = {entry.key: json.loads(entry.value) for entry in onnx.load(str(path)).metadata_props}
    assert metadata["tasksuccess.preprocessing"] == {"image_size": 64}
    assert metadata["tasksuccess.thresholds"] == classifier.thresholds
    assert metadata["tasksuccess.decoder_states"] == {"filter": classifier.decoder_states["filter"].to_dict()}


def test_the_onnx_runtime_backend_predicts_and_streams_as_pytorch(trained):
    classifier, folder, demos = trained
    torch_side = load(folder, precision="fp32")
    runtime = load(folder, backend="onnxruntime", precision="fp32")
    assert runtime.backend.name == "onnxruntime" and runtime.backend.precision == "fp32"
    np.testing.assert_allclose(runtime.predict_proba(demos[2]), torch_side.predict_proba(demos[2]), atol=1e-4)
    stream = runtime.stream()
    live = [stream.update(frame) for frame in demos[2].frames]
    np.testing.assert_allclose(live, torch_side.predict_proba(demos[2]), atol=1e-4)


def test_an_export_never_replaces_a_file_it_did_not_write(trained, tmp_path):
    classifier, _, _ = trained
    (tmp_path / "theirs.onnx").write_bytes(b"someone else's model")
    with pytest.raises(DataError, match="not written by tasksuccess"):
        classifier.export_onnx(tmp_path / "theirs.onnx", overwrite=True)
    assert (tmp_path / "theirs.onnx").read_bytes() == b"someone else's model"
    classifier.export_onnx(tmp_path / "ours.onnx")
    classifier.export_onnx(tmp_path / "ours.onnx", overwrite=True)  # our own export may be replaced


def test_sequence_models_are_not_exported(tmp_path):
    spec = model_spec("transformer")
    classifier = SuccessClassifier(spec.build(spec.make_config(image_size=64)), "transformer", Preprocessing(64))
    with pytest.raises(ConfigError, match="only frame models export"):
        classifier.export_onnx(tmp_path / "transformer.onnx")
    assert not (tmp_path / "transformer.onnx").exists()


@pytest.mark.slow
def test_bf16_keeps_fp32s_decisions_and_auto_uses_it_only_where_training_measured_so(trained):
    classifier, folder, demos = trained
    check = classifier.training.bf16_check
    frames = np.concatenate([demo.frames for demo in demos])
    classifier.precision = "fp32"
    full = classifier.predict(frames)
    classifier.precision = "bf16"
    assert np.mean(classifier.predict(frames) == full) >= 0.98
    classifier.precision = "auto"
    if cpu_has_fast_bf16():
        assert check.checked and 0.0 <= check.decision_agreement <= 1.0
    classifier.training.bf16_check = Bf16Check(checked=True, decision_agreement=0.5)
    assert classifier.inference_dtype is None  # bf16 changed decisions: auto stays in fp32
    classifier.training.bf16_check = check
    assert load(folder).precision == "auto" and load(folder, precision="bf16").precision == "bf16"
    with pytest.raises(ConfigError, match="precision"):
        classifier.precision = "fp16"
