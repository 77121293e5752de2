"""Every registered inference backend gives PyTorch fp32's numbers, in a batch and in a stream."""

import numpy as np
import pytest
import torch
from helpers.demos import square_demo

from tasksuccess.classifier import SuccessClassifier, load
from tasksuccess.demos.demo import Demo
from tasksuccess.core.errors import ConfigError
from tasksuccess.inference import Backend, backend_names, register_backend
from tasksuccess.models import model_spec
from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.training import fit
from tasksuccess.training.adapt import adapt_to_target

TOLERANCE = {"torch": 1e-6, "compiled": 1e-5, "onnxruntime": 1e-4, "openvino": 1e-4, "openvino-int8": 3e-2}
BF16_TOLERANCE = 3e-2  # of P(success), for a backend that computes in bf16 against PyTorch fp32
PRECISION = {"openvino-int8": "int8"}  # what a backend computes in when asked for fp32 (others: fp32)


def random_classifier(name: str = "fcn", **options) -> SuccessClassifier:
    """Two untrained networks, with frames of other demos than the tests' as quantisation frames (as fit keeps)."""
    spec = model_spec(name)
    config = spec.make_config(image_size=64, **({"width": 4} if name == "fcn" else {}), **options)
    torch.manual_seed(0)
    preprocessing = Preprocessing(64)
    quantisation_demos = [two_camera_demo(seed=seed) for seed in (7, 8)]
    quantisation_frames = torch.cat([preprocessing.resize_views(demo if config.camera_names() else demo.frames,
                                                                config.camera_names()) for demo in quantisation_demos])
    return SuccessClassifier([spec.build(config) for _ in range(2)], name, preprocessing, model_config=config,
                             precision="fp32", quantisation_frames=quantisation_frames)


def two_camera_demo(seed: int = 0) -> Demo:
    main, wrist = square_demo(0, seed=seed), square_demo(1, seed=seed + 1, size=48)
    return Demo(main.frames[:6], main.success[:6], name="two-cameras", views={"wrist": wrist.frames[:6]})


def test_every_backend_is_checked_here():
    assert set(backend_names()) == set(TOLERANCE)


@pytest.mark.parametrize("name", backend_names())
@pytest.mark.parametrize("cameras", ["", "main,wrist"])
def test_a_backend_gives_pytorch_fp32s_numbers_in_a_batch_and_in_a_stream(name, cameras):
    frames = two_camera_demo() if cameras else square_demo(0).frames[:6]
    classifier = random_classifier(cameras=cameras)
    expected = classifier.member_probabilities(frames, batch_size=1)
    classifier.use_backend(name)
    assert classifier.backend.name == name and classifier.backend.precision == PRECISION.get(name, "fp32")
    np.testing.assert_allclose(classifier.member_probabilities(frames, batch_size=1), expected, atol=TOLERANCE[name])
    np.testing.assert_allclose(classifier.member_probabilities(frames, batch_size=4), expected, atol=TOLERANCE[name])
    stream = classifier.stream()
    live = [stream.member_probabilities({"main": frames.frames[index], "wrist": frames.views["wrist"][index]}
                                        if cameras else frames[index]) for index in range(6)]
    np.testing.assert_allclose(np.stack(live, axis=1), expected, atol=TOLERANCE[name])


@pytest.mark.parametrize("name", backend_names())
def test_a_backend_asked_for_bf16_says_what_it_computes_in_and_stays_near_fp32(name):
    frames = square_demo(0).frames[:6]
    classifier = random_classifier()
    expected = classifier.member_probabilities(frames)
    classifier.precision = "bf16"
    classifier.use_backend(name)
    assert classifier.backend.precision in ("bf16", PRECISION.get(name, "fp32"))
    tolerance = BF16_TOLERANCE if classifier.backend.precision == "bf16" else TOLERANCE[name]
    np.testing.assert_allclose(classifier.member_probabilities(frames), expected, atol=tolerance)


@pytest.mark.parametrize("name", [name for name in backend_names() if name != "torch"])
def test_a_backend_that_runs_frame_models_refuses_a_window_model_by_name(name):
    with pytest.raises(ConfigError, match=f"the {name} backend runs frame models; transformer reads windows"):
        random_classifier("transformer").use_backend(name)


def test_an_unknown_backend_and_a_second_registration_are_refused():
    with pytest.raises(ConfigError, match="unknown backend 'tensorrt'; known: auto, .*torch"):
        random_classifier().use_backend("tensorrt")
    with pytest.raises(ConfigError, match="registered twice"):
        register_backend("torch")(type("Again", (Backend,), {}))


def test_an_adapted_copy_runs_its_own_weights_in_the_original_backend():
    """A backend that snapshots the networks must not keep running the original's BatchNorm statistics."""
    demos = [square_demo(index) for index in range(4)]
    classifier = fit("fcn", demos, image_size=64, width=4, epochs=1, folds=2, seed=0, progress=False, precision="fp32")
    assert classifier.backend.precision == "fp32", "fit(precision=...) is also the classifier's inference precision"
    target = [square_demo(index, seed=5) for index in range(2)]
    eager = adapt_to_target(classifier, target)
    adapted = adapt_to_target(classifier.use_backend("onnxruntime", threads=1), target)
    assert adapted.backend.name == "onnxruntime" and adapted.backend.members.networks is adapted.networks
    assert adapted.backend.options == {"threads": 1}
    frames = target[0].frames
    np.testing.assert_allclose(adapted.member_probabilities(frames), eager.member_probabilities(frames), atol=1e-4)
    assert not np.allclose(adapted.member_probabilities(frames), classifier.member_probabilities(frames), atol=1e-3)


def test_openvino_keeps_one_compiled_model_on_disk_and_a_second_load_reuses_it(tmp_path, monkeypatch):
    from tasksuccess.inference.openvino_backend import cache_folder

    monkeypatch.setenv("TASKSUCCESS_CACHE", str(tmp_path))
    frames = square_demo(0).frames[:3]
    classifier = random_classifier().use_backend("openvino")
    cached = sorted(cache_folder().iterdir())
    assert cache_folder() == tmp_path / "openvino" and cached
    again = random_classifier().use_backend("openvino")
    assert sorted(cache_folder().iterdir()) == cached
    np.testing.assert_array_equal(again.member_probabilities(frames), classifier.member_probabilities(frames))


def test_a_missing_inference_package_is_named_with_how_to_install_it(monkeypatch):
    import builtins

    real_import, missing = builtins.__import__, {"openvino", "onnxruntime"}

    def without(name, *args, **kwargs):
        if name in missing:
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", without)
    with pytest.raises(ConfigError, match=r"needs openvino: pip install openvino"):
        random_classifier().use_backend("openvino")
    with pytest.raises(ConfigError, match=r"needs onnxruntime: pip install 'tasksuccess\[onnx\]'"):
        random_classifier().use_backend("onnxruntime")
    missing = {"nncf"}
    with pytest.raises(ConfigError, match=r"needs nncf: pip install 'tasksuccess\[int8\]'"):
        random_classifier().use_backend("openvino-int8")


def test_auto_runs_frame_models_in_openvino_and_window_models_in_pytorch(tmp_path):
    classifier = random_classifier()
    classifier.save(tmp_path / "frame")
    assert load(tmp_path / "frame").backend.name == "openvino"
    assert random_classifier("transformer").use_backend("auto").backend.name == "torch"
    with pytest.raises(ConfigError, match="registered twice"):
        register_backend("auto")(type("Auto", (Backend,), {}))


def threads_inside_each_call(classifier: SuccessClassifier, size: int = 32) -> list[int]:
    """PyTorch's thread count while each network runs on a few frames."""
    seen = []
    for network in classifier.networks:
        network.register_forward_pre_hook(lambda module, inputs: seen.append(torch.get_num_threads()))
    classifier.predict_proba(np.zeros((2, size, size, 3), dtype=np.uint8))
    return seen


def test_threads_reach_the_backend_through_load_and_leave_the_process_setting_alone(tmp_path):
    random_classifier().save(tmp_path / "model")
    loaded = load(tmp_path / "model", threads=1)
    assert loaded.backend.name == "openvino" and loaded.backend.compiled.get_property("INFERENCE_NUM_THREADS") == 1
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        on_one = load(tmp_path / "model", backend="torch", threads=1)
        assert set(threads_inside_each_call(on_one)) == {1} and torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


@pytest.mark.parametrize("name", ["auto", *backend_names()])
@pytest.mark.parametrize("threads", [0, -1, 2.5, True, "two"])
def test_threads_that_are_not_a_whole_number_of_cores_are_refused_by_every_backend(name, threads):
    with pytest.raises(ConfigError, match=f"threads must be a whole number of cores, at least 1, or 'auto', got "
                                          f"{threads!r}"):
        random_classifier().use_backend(name, threads=threads)


def test_threads_auto_runs_on_the_cores_other_processes_leave_free(monkeypatch):
    from tasksuccess.core import hardware

    monkeypatch.setattr(hardware, "free_cores", lambda: 1)
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        classifier = random_classifier().use_backend("torch", threads="auto")
        assert classifier.backend.options["threads"] == 1
        assert set(threads_inside_each_call(classifier)) == {1} and torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


def test_load_runs_on_the_free_cores_by_default(tmp_path, monkeypatch):
    from tasksuccess.core import hardware

    random_classifier().save(tmp_path / "model")
    monkeypatch.setattr(hardware, "free_cores", lambda: 1)
    assert load(tmp_path / "model").backend.options["threads"] == 1
    assert load(tmp_path / "model", threads=None).backend.options["threads"] is None


def test_int8_says_how_many_decisions_it_keeps_and_reuses_its_quantised_graph(tmp_path, monkeypatch):
    from tasksuccess.inference.openvino_backend import cache_folder

    monkeypatch.setenv("TASKSUCCESS_CACHE", str(tmp_path))
    classifier = random_classifier()
    quantisation_frames = classifier.quantisation_frames.permute(0, 2, 3, 1).numpy()  # at the input size already
    fp32_probabilities = classifier.member_probabilities(quantisation_frames).mean(axis=0)
    threshold = classifier.thresholds["frame"] = float(np.median(fp32_probabilities))  # decisions INT8 can flip
    fp32_decisions = fp32_probabilities >= threshold
    classifier.use_backend("openvino-int8")
    int8_decisions = classifier.member_probabilities(quantisation_frames).mean(axis=0) >= threshold
    assert classifier.backend.decision_agreement == pytest.approx(float((fp32_decisions == int8_decisions).mean()))
    quantised = sorted(path.name for path in cache_folder().glob("int8-*"))
    assert quantised, "the quantised graph is kept in the cache"
    again = random_classifier()
    again.thresholds["frame"] = threshold  # the same model, saved thresholds included
    again.use_backend("openvino-int8")
    assert sorted(path.name for path in cache_folder().glob("int8-*")) == quantised
    frames = square_demo(0).frames[:3]
    np.testing.assert_array_equal(again.member_probabilities(frames), classifier.member_probabilities(frames))
    monkeypatch.setattr("tasksuccess.inference.openvino_int8_backend.QUANTISATION_RECIPE", "another recipe")
    again.use_backend("openvino-int8")
    assert len(list(cache_folder().glob("int8-*.xml"))) == 2, "another way of quantising never reads the old graph"


def test_int8_warns_when_it_changes_too_many_decisions(monkeypatch):
    from tasksuccess.inference.openvino_int8_backend import OpenVinoInt8Backend

    monkeypatch.setattr(OpenVinoInt8Backend, "_decision_agreement", lambda self: 0.9)
    with pytest.warns(RuntimeWarning, match="keeps the decision of only 90.0% of its quantisation frames"):
        random_classifier().use_backend("openvino-int8")


def test_int8_without_quantisation_frames_says_so():
    classifier = random_classifier()
    classifier.quantisation_frames = None
    with pytest.raises(ConfigError, match="INT8 quantises on the quantisation frames"):
        classifier.use_backend("openvino-int8")
