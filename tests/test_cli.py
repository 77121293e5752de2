import csv
import io
import json

import numpy as np
import pytest
from helpers.demos import square_demo

from tasksuccess.cli import build_parser, main
from tasksuccess import load
from tasksuccess.demos import read_demo, read_demos, write_demos
from tasksuccess.demos.demo import Demo


@pytest.fixture
def data_folder(tmp_path, square_demos):
    write_demos(square_demos, tmp_path / "data")
    return tmp_path / "data"


def run_cli(capsys, *argv):
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_every_command_has_help(capsys):
    for command in (["demos", "synth"], ["demos", "sim"], ["demos", "show"], ["train"], ["adapt"], ["ensemble"], ["evaluate"], ["predict"],
                    ["models"]):
        with pytest.raises(SystemExit) as exit_info:
            build_parser().parse_args([*command, "--help"])
        assert exit_info.value.code == 0
        assert "usage: tasksuccess" in capsys.readouterr().out


@pytest.mark.slow
def test_train_evaluate_predict_from_the_command_line(tmp_path, capsys, data_folder):
    code, out, _ = run_cli(capsys, "train", str(data_folder), "--model", "fcn", "--out", str(tmp_path / "model"),
                           "--epochs", "1", "--image-size", "64", "--width", "8", "--no-progress")
    assert code == 0 and "trained fcn on 5 demos" in out
    assert json.loads((tmp_path / "model" / "model.json").read_text())["training"]["config"]["epochs"] == 1

    code, _, err = run_cli(capsys, "train", str(data_folder), "--model", "t-fcn", "--out", str(tmp_path / "narrow"),
                           "--epochs", "1", "--image-size", "64", "--width", "8", "--timing-weight", "0.5", "--no-progress")
    saved = json.loads((tmp_path / "narrow" / "model.json").read_text())["model_config"]
    assert code == 0 and saved == {"image_size": 64, "width": 8, "cameras": "", "trunk": "efficientnet-lite0",
                                   "frozen_trunk_stages": 3, "timing_weight": 0.5,
                                   "target_timing": False, "target_consistency": 0.0, "target_pseudo_labels": 0.0}, err

    code, out, _ = run_cli(capsys, "evaluate", str(tmp_path / "model"), str(data_folder), "--report", str(tmp_path / "eval"),
                           "--no-progress")
    assert code == 0 and "ROC-AUC" in out
    assert (tmp_path / "eval" / "metrics.json").exists() and (tmp_path / "eval" / "probabilities.png").exists()

    csv_path = tmp_path / "p.csv"
    code, _, _ = run_cli(capsys, "predict", str(tmp_path / "model"), str(data_folder / "demo_000"), "--out", str(csv_path))
    rows = list(csv.DictReader(io.StringIO(csv_path.read_text())))
    assert code == 0 and len(rows) == 24 and set(rows[0]) == {"frame", "time_s", "p_success", "decision", "uncertainty",
                                                              "uncertain"}
    assert all(0.0 <= float(row["p_success"]) <= 1.0 for row in rows)

    code, out, _ = run_cli(capsys, "export", str(tmp_path / "model"), "--out", str(tmp_path / "model.onnx"))
    assert code == 0 and (tmp_path / "model.onnx").stat().st_size > 0 and "success_probability" in out
    code, _, _ = run_cli(capsys, "predict", str(tmp_path / "model"), str(data_folder / "demo_000"), "--backend",
                         "onnxruntime", "--precision", "fp32", "--out", str(tmp_path / "ort.csv"))
    runtime_rows = list(csv.DictReader(io.StringIO((tmp_path / "ort.csv").read_text())))
    assert code == 0 and [row["decision"] for row in runtime_rows] == [row["decision"] for row in rows]

    (tmp_path / "model" / "notes.txt").write_text("mine")  # --overwrite replaces what tasksuccess wrote, only that
    code, _, err = run_cli(capsys, "train", str(data_folder), "--model", "fcn", "--out", str(tmp_path / "model"),
                           "--epochs", "1", "--image-size", "64", "--width", "8", "--no-progress", "--seed", "3",
                           "--overwrite")
    assert code == 0, err
    assert (tmp_path / "model" / "notes.txt").read_text() == "mine"
    assert json.loads((tmp_path / "model" / "model.json").read_text())["training"]["config"]["seed"] == 3
    csv_path.write_text("frame,time_s,p_success,label\n0,0.000000,0.500000,1\n")  # as predict wrote before `decision`
    code, _, err = run_cli(capsys, "predict", str(tmp_path / "model"), str(data_folder / "demo_000"), "--out",
                           str(csv_path), "--overwrite")
    assert code == 0 and csv_path.read_text().startswith("frame,time_s,p_success,decision,uncertainty,uncertain\n"), err
    code, _, err = run_cli(capsys, "evaluate", str(tmp_path / "model"), str(data_folder), "--report",
                           str(tmp_path / "eval"), "--no-progress", "--overwrite")
    assert code == 0, err


def test_predict_writes_the_progress_of_a_model_with_a_timing_path(tmp_path, capsys, data_folder):
    code, _, err = run_cli(capsys, "train", str(data_folder), "--model", "t-fcn", "--trunk", "paper", "--out",
                           str(tmp_path / "model"), "--epochs", "1", "--image-size", "64", "--width", "4",
                           "--no-progress")
    assert code == 0, err
    code, out, err = run_cli(capsys, "predict", str(tmp_path / "model"), str(data_folder / "demo_000"))
    rows = list(csv.DictReader(io.StringIO(out)))
    assert code == 0 and out.splitlines()[0] == "frame,time_s,p_success,decision,uncertainty,uncertain,progress", err
    expected = load(tmp_path / "model").predict_progress(read_demos(data_folder / "demo_000")[0])
    np.testing.assert_allclose([float(row["progress"]) for row in rows], expected, atol=1e-5)


def test_train_refuses_to_overwrite_a_model_folder(tmp_path, capsys, data_folder):
    (tmp_path / "model").mkdir()
    (tmp_path / "model" / "notes.txt").write_text("mine")
    code, _, err = run_cli(capsys, "train", str(data_folder), "--out", str(tmp_path / "model"))
    assert code == 1 and "did not write" in err
    assert (tmp_path / "model" / "notes.txt").read_text() == "mine"


def test_demos_show_summarises_a_folder(capsys, data_folder):
    code, out, _ = run_cli(capsys, "demos", "show", str(data_folder))
    assert code == 0
    assert "demo_004" in out and "5 demos, 120 frames, 25.0% success" in out


def test_demos_show_reads_a_plain_folder_of_frames_and_prints_warnings_as_one_line(tmp_path, capsys, data_folder):
    code, out, _ = run_cli(capsys, "demos", "show", str(data_folder / "demo_000" / "Non-success"))
    assert code == 0 and "1 demos, 18 frames" in out and "unlabelled" not in out
    for path in (data_folder / "demo_000" / "Success").iterdir():
        path.rename(path.with_name("done_" + path.name))
    code, out, err = run_cli(capsys, "demos", "show", str(data_folder / "demo_000"))
    assert code == 0 and err.count("\n") == 1 and err.startswith("tasksuccess: warning: ") and "frame numbers" in err


def test_demos_show_lists_every_camera_read(tmp_path, capsys):
    demos = [square_demo(index, frames=6) for index in range(2)]
    write_demos([Demo(demo.frames, demo.success, fps=10, name=demo.name, views={"wrist": demo.frames[:, ::-1].copy()})
                 for demo in demos], tmp_path / "data", format="lerobot")
    code, out, err = run_cli(capsys, "demos", "show", str(tmp_path / "data"), "--camera", "all")
    rows = out.splitlines()[2:4]
    assert code == 0 and all("observation.images.main, observation.images.wrist" in row for row in rows), out + err
    code, out, _ = run_cli(capsys, "demos", "show", str(tmp_path / "data"))
    assert code == 0 and "observation.images.main" in out and "observation.images.wrist" not in out


@pytest.mark.slow
def test_predict_into_a_closed_pipe_stops_quietly(tmp_path, data_folder):
    """`tasksuccess predict ... | head`: the reader leaves early, the writer stops without a traceback."""
    import fcntl
    import os
    import subprocess
    import sys

    from tasksuccess.training import fit

    fit("fcn", read_demos(data_folder)[:2], epochs=1, validation="holdout", image_size=64, width=8,
        progress=False).save(tmp_path / "model")
    frames = tmp_path / "many"
    frames.mkdir()
    for index, path in enumerate(sorted((data_folder / "demo_000" / "Non-success").iterdir()) * 40):
        (frames / f"Im{index:05d}.png").write_bytes(path.read_bytes())
    read_end, write_end = os.pipe()
    fcntl.fcntl(read_end, 1031, 4096)  # F_SETPIPE_SZ: a one-page pipe, so the writer blocks until the reader leaves
    child = subprocess.Popen([sys.executable, "-m", "tasksuccess", "predict", str(tmp_path / "model"), str(frames)],
                             stdout=write_end, stderr=subprocess.PIPE, text=True)
    os.close(write_end)
    first = os.read(read_end, 64).decode()
    os.close(read_end)
    _, err = child.communicate(timeout=300)
    assert first.startswith("frame,time_s,p_success,decision")
    assert child.returncode == 141 and "Traceback" not in err and "BrokenPipe" not in err, err


def test_demos_synth_writes_readable_demos(tmp_path, capsys):
    code, out, _ = run_cli(capsys, "demos", "synth", "--out", str(tmp_path / "s"), "--demos", "2", "--size", "64")
    demos = read_demos(tmp_path / "s")
    assert code == 0 and len(demos) == 2 and demos[0].frames.shape[1:] == (64, 64, 3)


def test_models_lists_the_registry_with_what_each_reads(capsys):
    code, out, _ = run_cli(capsys, "models")
    rows = {line.split()[0]: line.split()[1] for line in out.splitlines()[2:] if line.strip()}
    assert code == 0 and rows["fcn"] == "frame" and rows["attention-rnn"] == rows["transformer"] == "window"
    assert "window=10" in out and "hidden=500" in out and "heads=4" in out


def test_a_sequence_model_trains_on_a_saved_embedder_from_the_command_line(tmp_path, capsys, data_folder):
    common = ["--epochs", "1", "--folds", "2", "--no-progress"]
    run_cli(capsys, "train", str(data_folder), "--model", "fcn", "--out", str(tmp_path / "fcn"), "--image-size", "64",
            "--width", "8", *common)
    code, out, err = run_cli(capsys, "train", str(data_folder), "--model", "attention-rnn", "--embedder",
                             str(tmp_path / "fcn"), "--window", "4", "--hidden", "16", "--out", str(tmp_path / "rnn"), *common)
    assert code == 0, err
    saved = json.loads((tmp_path / "rnn" / "model.json").read_text())
    assert saved["model_config"]["window"] == 4 and saved["model_config"]["image_size"] == 64
    assert saved["training"]["embedder"]["source"] == str(tmp_path / "fcn")
    code, out, _ = run_cli(capsys, "predict", str(tmp_path / "rnn"), str(data_folder / "demo_000"))
    assert code == 0 and len(out.strip().splitlines()) == 1 + 24


@pytest.mark.parametrize(
    "argv, message",
    [
        (["demos", "show", "/nonexistent/folder"], "no such folder"),
        (["evaluate", "/nonexistent/model", "/nonexistent/data"], "no such model folder"),
        (["train", "/nonexistent/data", "--out", "/tmp/unused-model-folder"], "no such folder"),
        (["demos", "synth", "--out", "/tmp/unused", "--condition", "moon"], "condition"),
    ],
)
def test_user_errors_give_one_line_and_non_zero_exit(capsys, argv, message):
    code, _, err = run_cli(capsys, *argv)
    assert code == 1
    assert err.startswith("tasksuccess: error:") and message in err
    assert len(err.strip().splitlines()) == 1


def test_debug_shows_the_traceback(capsys):
    with pytest.raises(Exception, match="no such folder"):
        main(["--debug", "demos", "show", "/nonexistent/folder"])


def test_demos_sim_writes_simulator_demos_and_lists_tasks(tmp_path, capsys):
    code, out, _ = run_cli(capsys, "demos", "sim", "--list")
    assert code == 0 and "drawer-close" in out and "the drawer is shut" in out and "random:SEED" in out
    code, out, _ = run_cli(capsys, "demos", "sim", "--task", "drawer-close", "--demos", "1", "--size", "64",
                           "--out", str(tmp_path / "sim"))
    demos = read_demos(tmp_path / "sim")
    assert code == 0 and len(demos) == 1 and demos[0].task == "drawer-close"
    assert demos[0].frames.shape[1:] == (64, 64, 3) and demos[0].success.any()


def test_simulator_demos_from_two_cameras_train_a_model_that_reads_both(tmp_path, capsys):
    code, _, err = run_cli(capsys, "demos", "sim", "--task", "drawer-close", "--demos", "2", "--failures", "1", "--size",
                           "64", "--cameras", "main,top", "--format", "lerobot", "--out", str(tmp_path / "sim"))
    assert code == 0, err
    keys = "observation.images.main,observation.images.top"
    demos = read_demos(tmp_path / "sim", camera=keys)  # the LeRobot reader reads the first camera unless told
    assert demos[0].cameras == keys.split(",")
    assert not np.array_equal(demos[0].frames, demos[0].views["observation.images.top"])
    code, out, err = run_cli(capsys, "train", str(tmp_path / "sim"), "--camera", keys, "--model", "fcn", "--cameras", "all",
                             "--image-size", "64", "--width", "8", "--epochs", "1", "--out", str(tmp_path / "model"),
                             "--no-progress")
    saved = json.loads((tmp_path / "model" / "model.json").read_text())["model_config"]
    assert code == 0 and saved["cameras"] == "observation.images.main,observation.images.top", err
    code, _, err = run_cli(capsys, "demos", "sim", "--task", "drawer-close", "--cameras", "main,top", "--out",
                           str(tmp_path / "kitchen"))
    assert code == 1 and "--format lerobot" in err and not (tmp_path / "kitchen").exists()


def test_train_with_target_and_target_validation_folders(tmp_path, capsys, data_folder):
    write_demos([square_demo(index, seed=3) for index in range(2)], tmp_path / "target")
    code, out, err = run_cli(capsys, "train", str(data_folder), "--model", "adda", "--target", str(tmp_path / "target"),
                             "--target-val", str(tmp_path / "target"), "--out", str(tmp_path / "model"),
                             "--epochs", "1", "--image-size", "64", "--width", "8", "--no-progress")
    assert code == 0, err
    training = json.loads((tmp_path / "model" / "model.json").read_text())["training"]
    assert training["target_data"]["demos"] == 2
    assert training["validation"]["mode"] == "labelled target-validation demos"


def test_domain_adaptation_without_target_folder_is_a_one_line_error(tmp_path, capsys, data_folder):
    code, _, err = run_cli(capsys, "train", str(data_folder), "--model", "t-fcn-adda", "--out", str(tmp_path / "model"))
    assert code == 1 and "--target DIR" in err and len(err.strip().splitlines()) == 1


def test_decision_flags_reach_the_model_and_predict_shows_uncertainty(tmp_path, capsys, data_folder):
    code, out, err = run_cli(capsys, "train", str(data_folder), "--model", "fcn", "--out", str(tmp_path / "model"),
                             "--epochs", "1", "--image-size", "64", "--folds", "2", "--threshold-rule", "balanced",
                             "--decoder", "filter", "--calibration", "temperature", "--augment", "--no-progress")
    assert code == 0, err
    description = json.loads((tmp_path / "model" / "model.json").read_text())
    assert description["members"] == 2 and description["decoder"] == "filter"
    assert description["calibration"]["method"] == "temperature" and description["training"]["config"]["augment"] == "on"
    assert description["training"]["threshold"]["rule"] == "balanced"
    code, _, err = run_cli(capsys, "predict", str(tmp_path / "model"), str(data_folder / "demo_000"),
                           "--out", str(tmp_path / "p.csv"), "--decoder", "frame")
    rows = list(csv.DictReader(open(tmp_path / "p.csv")))
    assert code == 0 and len(rows) == 24 and set(rows[0]) == {"frame", "time_s", "p_success", "decision", "uncertainty",
                                                              "uncertain"}
    threshold = description["thresholds"]["frame"]
    assert all(int(row["decision"]) == (float(row["p_success"]) >= threshold) for row in rows)
    classifier = load(tmp_path / "model")
    from_api = classifier.predict_uncertain(read_demo(data_folder / "demo_000", image_size=64), decoder="frame")
    assert [int(row["uncertain"]) for row in rows] == from_api.astype(int).tolist()


def test_adapt_writes_a_new_model_and_leaves_the_old_one_alone(tmp_path, capsys, data_folder):
    run_cli(capsys, "train", str(data_folder), "--model", "fcn", "--out", str(tmp_path / "model"), "--epochs", "1",
            "--image-size", "64", "--width", "8", "--folds", "2", "--no-progress")
    before = {path.name: path.read_bytes() for path in (tmp_path / "model").iterdir()}
    write_demos([square_demo(index, seed=3) for index in range(2)], tmp_path / "scene")  # labels go unread
    code, out, err = run_cli(capsys, "adapt", str(tmp_path / "model"), str(tmp_path / "scene"),
                             "--out", str(tmp_path / "adapted"))
    assert code == 0, err
    adapted = json.loads((tmp_path / "adapted" / "model.json").read_text())
    assert adapted["training"]["batch_norm_statistics"] == "target frames (AdaBN)"
    assert adapted["training"]["threshold"]["rule"] == "blend"  # auto with a new scene
    assert before == {path.name: path.read_bytes() for path in (tmp_path / "model").iterdir()}
    code, _, err = run_cli(capsys, "adapt", str(tmp_path / "model"), str(tmp_path / "scene"),
                           "--out", str(tmp_path / "adapted"))
    assert code == 1 and "already holds a model" in err


def test_a_backbone_model_from_the_command_line_names_its_weights(tmp_path, capsys, data_folder, monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf-home"))
    base = ["train", str(data_folder), "--model", "nasnet", "--backbone", "resnet10t", "--image-size", "64", "--epochs", "1",
            "--validation", "holdout", "--no-progress"]
    code, _, err = run_cli(capsys, *base, "--out", str(tmp_path / "none"))
    assert code == 1 and err.count("\n") == 1 and "--backbone-weights PATH" in err and "--random-init" in err
    assert not (tmp_path / "none").exists()
    code, out, err = run_cli(capsys, *base, "--random-init", "--out", str(tmp_path / "model"))
    assert code == 0, err
    saved = json.loads((tmp_path / "model" / "model.json").read_text())
    assert saved["model_config"]["random_init"] is True and saved["training"]["backbone"]["weights"]["source"] == "random"
    code, out, _ = run_cli(capsys, "evaluate", str(tmp_path / "model"), str(data_folder), "--no-progress")
    assert code == 0 and "nasnet (resnet10t, random init, not pretrained)" in out


def test_a_model_reads_new_data_as_it_read_its_training_data(tmp_path, capsys):
    """model.json remembers the format, camera and reader options; predict, evaluate and adapt reuse them."""
    demos = []
    for index in range(3):
        demo = square_demo(index, frames=12)
        wrist = np.ascontiguousarray(demo.frames[:, ::-1])  # another camera: the scene upside down
        demos.append(Demo(demo.frames, demo.success, fps=10, name=demo.name, views={"wrist": wrist}))
    write_demos(demos, tmp_path / "data", format="lerobot")
    code, _, err = run_cli(capsys, "train", str(tmp_path / "data"), "--model", "fcn", "--out", str(tmp_path / "model"),
                           "--camera", "observation.images.wrist", "--epochs", "1", "--image-size", "64", "--width", "8",
                           "--folds", "2", "--no-progress")
    assert code == 0, err
    data = json.loads((tmp_path / "model" / "model.json").read_text())["training"]["data"]
    assert data["reading"] == {"format": "lerobot", "options": {"camera": "observation.images.wrist"}}
    assert data["cameras"] == ["observation.images.wrist"]

    def predicted(*extra):
        csv_path = tmp_path / f"p{len(list(tmp_path.glob('p*.csv')))}.csv"
        code, _, err = run_cli(capsys, "predict", str(tmp_path / "model"), str(tmp_path / "data"), "--episodes", "0",
                               "--out", str(csv_path), *extra)
        assert code == 0, err
        return [row["p_success"] for row in csv.DictReader(io.StringIO(csv_path.read_text()))], err

    remembered, quiet = predicted()
    wrist, _ = predicted("--camera", "observation.images.wrist")
    front, warned = predicted("--camera", "observation.images.main")
    assert remembered == wrist and remembered != front
    assert "read from camera 'observation.images.main'" in warned and "learned from" in warned and not quiet
    code, out, err = run_cli(capsys, "adapt", str(tmp_path / "model"), str(tmp_path / "data"), "--out",
                             str(tmp_path / "adapted"))
    assert code == 0 and "camera" not in err, err



def test_every_reader_option_of_every_format_is_a_flag_that_reaches_its_reader(tmp_path, monkeypatch):
    """The flags come from the format registry: each option a reader takes is offered, with that format's help."""
    from tasksuccess.cli import build_parser
    from tasksuccess.cli.common import reader_options_given
    from tasksuccess.demos import format_names
    from tasksuccess.demos.formats import demo_format, reader_options

    offered = {option.name: option for option in reader_options()}
    for entry in map(demo_format, format_names()):
        for name in entry.options(entry.read):
            assert f"{entry.name}" in offered[name].help and entry.option_help[name] in offered[name].help
            args = build_parser().parse_args(["demos", "show", "x", "--" + name.replace("_", "-"), "7"])
            assert reader_options_given(args)[name] == offered[name].type("7")
    assert demo_format("video").options(demo_format("video").read) == ["fps"]


def test_a_format_whose_reader_option_has_no_help_is_refused_when_it_registers():
    from tasksuccess.demos import format_names
    from tasksuccess.demos.formats import register_format

    def find_things(path, colour: str = "red"):
        return []

    with pytest.raises(ValueError, match="reader option.s. colour have no option_help"):
        register_format("things", detect=lambda path: False, description="things")(find_things)
    assert "things" not in format_names()


def test_train_adds_the_labelled_rollouts_of_a_folder(tmp_path, capsys, data_folder):
    from tasksuccess import load
    from tasksuccess.demos.images import write_image
    from tasksuccess.demos.labels_file import set_first_success

    rollouts = tmp_path / "rollouts"  # a folder of one folder of frames per episode, two of three labelled
    for index in range(3):
        (rollouts / f"episode_{index}").mkdir(parents=True)
        for number, frame in enumerate(square_demo(index, seed=9).frames):
            write_image(rollouts / f"episode_{index}" / f"{number}.png", frame)
    set_first_success(rollouts, "episode_0", 20)
    set_first_success(rollouts, "episode_2", None)
    (rollouts / "episode_1" / "5.png").write_bytes(b"not a png")  # the unlabelled one fails if it is ever decoded
    train = ["train", str(data_folder), "--model", "fcn", "--epochs", "1", "--image-size", "64", "--width", "8",
             "--folds", "2", "--no-progress"]
    assert run_cli(capsys, *train, "--out", str(tmp_path / "plain"))[0] == 0
    code, out, err = run_cli(capsys, *train, "--out", str(tmp_path / "added"), "--add", str(rollouts))
    assert code == 0 and f"added 2 labelled episodes of 3 from {rollouts}" in out, err
    added = load(tmp_path / "added")
    assert added.training.extra_data.names == ["episode_0", "episode_2"]
    frames = square_demo(7).frames
    assert not np.array_equal(load(tmp_path / "plain").predict_proba(frames), added.predict_proba(frames))


def test_threads_takes_a_number_of_cores_or_auto():
    parser = build_parser()
    assert parser.parse_args(["predict", "model", "demo", "--threads", "auto"]).threads == "auto"
    assert parser.parse_args(["predict", "model", "demo", "--threads", "2"]).threads == 2
