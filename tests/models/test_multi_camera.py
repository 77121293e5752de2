"""Frame models that read several cameras: one trunk per view, fused; trained, streamed, exported and used as a reward."""

import gymnasium
import numpy as np
import pytest
from helpers.demos import square_demo

from tasksuccess.demos.demo import Demo
from tasksuccess.core.errors import ConfigError, DataError
from tasksuccess.models.fcn import MultiViewTrunk
from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.reward import SuccessReward
from tasksuccess.training import fit


def two_camera_demo(index: int) -> Demo:
    """The success square is seen by the wrist camera only: a model must read both views to be right."""
    main = square_demo(index, seed=0)
    wrist = square_demo(index, seed=1, size=48)
    main.frames[:] = square_demo(index, seed=0, success_from=10**6).frames  # the main camera never shows it
    return Demo(main.frames, main.success, name=main.name, views={"wrist": wrist.frames})


@pytest.fixture(scope="module", params=["fcn", "t-fcn-adda"])
def trained(request):
    demos = [two_camera_demo(index) for index in range(5)]
    target = [two_camera_demo(index + 10) for index in range(2)] if request.param == "t-fcn-adda" else None
    classifier = fit(request.param, demos, target=target, cameras="all", image_size=64, width=8, epochs=12, seed=0,
                     validation="holdout", progress=False)
    return classifier, demos


def test_the_views_are_resolved_from_the_demos_and_fused_after_one_shared_trunk(trained):
    classifier, _ = trained
    assert classifier.model_config.cameras == "main,wrist"
    trunk = classifier.network.encoder if hasattr(classifier.network, "encoder") else classifier.network.trunk
    assert isinstance(trunk, MultiViewTrunk) and trunk.views == 2


def test_streaming_one_frame_per_camera_gives_the_episodes_numbers(trained):
    classifier, demos = trained
    demo = demos[0]
    probabilities = classifier.predict_proba(demo)
    stream = classifier.stream()
    streamed = [stream.update({"main": demo.frames[t], "wrist": demo.views["wrist"][t]}) for t in range(len(demo))]
    np.testing.assert_allclose(streamed, probabilities, atol=1e-5)
    with pytest.raises(DataError, match="reads 2 cameras"):
        classifier.predict_proba(demo.frames)


def test_the_wrist_view_carries_the_decision(trained):
    classifier, demos = trained
    labels = np.concatenate([demo.success for demo in demos])
    decisions = np.concatenate([classifier.predict(demo) for demo in demos])
    assert np.mean(decisions == labels) > 0.9


def test_a_multi_camera_model_exports_to_onnx_and_runs_as_a_reward(trained, tmp_path):
    pytest.importorskip("onnxruntime")
    classifier, demos = trained
    classifier.precision = "fp32"
    expected = classifier.predict_proba(demos[1], decoder="frame")
    classifier.use_backend("onnxruntime")
    try:
        np.testing.assert_allclose(classifier.predict_proba(demos[1], decoder="frame"), expected, atol=1e-4)
    finally:
        classifier.use_backend("torch")
    demo = demos[1]

    class TwoCameras(gymnasium.Env):
        def reset(self, **kwargs):
            self.t = 0
            return self._observation(), {}

        def step(self, action):
            self.t += 1
            return self._observation(), 0.0, False, False, {}

        def _observation(self):
            return {"pixels": {"main": demo.frames[self.t], "wrist": demo.views["wrist"][self.t]}}

    wrapped = SuccessReward(TwoCameras(), classifier, observation_key="pixels", reward="probability",
                            terminate_on_success=False)
    _, info = wrapped.reset()
    rewards = [wrapped.step(None)[1] for _ in range(len(demo) - 1)]
    np.testing.assert_allclose([info["success_probability"], *rewards], classifier.predict_proba(demo), atol=1e-5)


def test_cameras_all_on_demos_read_with_one_camera_of_several_says_so(tmp_path):
    """What a model learns from is saved with it: 'all' that comes out as one camera of two is said, not silent."""
    import warnings

    from tasksuccess.demos import read_demos, write_demos
    from tasksuccess.core.errors import DataWarning

    demos = [square_demo(index, frames=12) for index in range(3)]
    write_demos([Demo(demo.frames, demo.success, fps=10, name=demo.name, views={"wrist": demo.frames[:, ::-1].copy()})
                 for demo in demos], tmp_path / "data", format="lerobot")
    options = dict(cameras="all", image_size=64, width=8, epochs=1, validation="holdout", progress=False)
    with pytest.warns(DataWarning, match=r"cameras='all', but the training demos were read with one camera "
                                         r"\(observation.images.main\) of the lerobot data; read them with "
                                         r"camera='all' \(--camera all\) to learn from every camera"):
        one = fit("fcn", read_demos(tmp_path / "data"), **options)
    assert one.model_config.cameras == "observation.images.main"
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)  # every camera read, or a format of one camera: nothing to say
        every = fit("fcn", read_demos(tmp_path / "data", camera="all"), **options)
        write_demos(demos, tmp_path / "kitchen")
        fit("fcn", read_demos(tmp_path / "kitchen"), **options)
    assert every.model_config.cameras == "observation.images.main,observation.images.wrist"


def test_sequence_models_refuse_cameras():
    with pytest.raises(ConfigError, match="sequence models read one camera"):
        fit("transformer", [two_camera_demo(index) for index in range(2)], cameras="all", image_size=64, epochs=1,
            progress=False)


def test_a_single_view_fcn_is_the_papers_network():
    from tasksuccess.models import model_spec

    spec = model_spec("fcn")
    network = spec.build(spec.make_config(image_size=64))
    assert not isinstance(network.trunk, MultiViewTrunk)
    assert network(Preprocessing.scale(Preprocessing(64).resize(square_demo(0).frames)))["logits"].shape == (24, 2)
