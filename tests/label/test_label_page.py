"""The labelling page: marked in a real browser (Playwright driving Debian's chromium), written as labels.csv."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from helpers.demos import square_demo
from helpers.images import image_folders
from helpers.label_page import call, files_of, open_page, post, wait_saved
from helpers.videos import square_videos

from tasksuccess.core.errors import DataError
from tasksuccess.demos import read_demos, write_demos
from tasksuccess.demos.video_files import write_video
from tasksuccess.label import label_folder
from tasksuccess.label.label_folder import LOCK_FILE, LabelFolder
from tasksuccess.label.server import LabelServer

SCREENSHOTS = os.environ.get("TASKSUCCESS_SCREENSHOTS")  # a folder: the browser test saves its screenshot there too


def test_two_demos_marked_with_the_keyboard_are_written_to_labels_csv_and_read_back(tmp_path, browser):
    from tasksuccess.demos.synthetic import synthesize
    from tasksuccess.training import fit

    folder = tmp_path / "videos"
    folder.mkdir()
    for index, demo in enumerate(synthesize(3, size=96, seed=50)):
        write_video(folder / f"demo_{index}.mp4", demo.frames, demo.fps)
    lengths = [len(demo) for demo in read_demos(folder)]
    before = files_of(folder)
    model = fit("fcn", synthesize(5, size=64, seed=0), epochs=6, image_size=64, width=8, progress=False, seed=0)
    with LabelServer(folder, model=model).start() as server:
        first, second, third = server.page.order  # the model's ranking by doubt
        last = lengths[first] - 1
        page = open_page(browser, server)
        assert page.text_content("#model-name") == f"model: {model.display_name}"
        assert page.evaluate("document.body.dataset.demo") == str(first)
        page.keyboard.press("End")
        page.keyboard.press("ArrowRight")
        assert page.evaluate("document.body.dataset.frame") == str(last)  # the last frame stops it
        page.keyboard.press("Home")
        for _ in range(3):
            page.keyboard.press("Shift+ArrowRight")
        page.keyboard.press("ArrowLeft")
        page.keyboard.press("ArrowLeft")
        assert page.evaluate("document.body.dataset.frame") == "28"
        page.keyboard.press("s")
        wait_saved(page, f"demo_{first} success from frame 28")
        page.keyboard.press("]")
        page.wait_for_function(f"() => document.body.dataset.demo === '{second}'")
        page.keyboard.press("n")
        wait_saved(page, f"demo_{second} never succeeds")
        assert page.text_content("#label-text") == "never succeeds"
        assert [item.text_content() for item in page.query_selector_all("#demos li .mark")] == ["\u2713", "\u2713", "\u2013"]
        page.keyboard.press("]")
        page.wait_for_function(f"() => document.body.dataset.demo === '{third}' && "
                               "document.getElementById('curve').dataset.drawn")
        screenshot = tmp_path / "label-page.png"
        page.screenshot(path=str(screenshot))
        page.close()
    assert screenshot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    if SCREENSHOTS:
        shutil.copy(screenshot, Path(SCREENSHOTS) / "label-page.png")

    assert (folder / "labels.csv").read_text() == f"demo,first_success_frame\ndemo_{first},28\ndemo_{second},\n"
    demos = read_demos(folder)
    assert demos[first].success_index == 28 and demos[first].success.sum() == last + 1 - 28
    assert demos[second].labelled and not demos[second].success.any()
    assert not demos[third].labelled  # not marked: unlabelled, and the folder still reads
    after = files_of(folder)
    assert {name: after[name] for name in before} == before  # the videos are untouched
    assert set(after) - set(before) == {"labels.csv", label_folder.STATE_FILE}  # the lock went with the page

    with LabelServer(folder).start() as server:  # reopening shows what was marked
        page = open_page(browser, server)
        assert page.evaluate("document.body.dataset.demo") == str(third)  # it opens the first unlabelled demo
        page.click(f"#demos li[data-index='{second}']")
        page.wait_for_function(f"() => document.body.dataset.demo === '{second}'")
        assert page.text_content("#label-text") == "never succeeds"
        page.click(f"#demos li[data-index='{first}']")
        page.wait_for_function(f"() => document.body.dataset.demo === '{first}'")
        assert page.text_content("#label-text") == "success from frame 28"
        assert page.evaluate("document.body.dataset.frame") == "28"
        page.close()


def test_the_model_curve_suggests_a_frame_that_a_keypress_accepts(tmp_path, browser):
    folder = square_videos(tmp_path / "videos", count=1)

    class Certain:  # a stand-in model: sure of success from frame 12 on
        display_name, decoder = "stand-in", "frame"

        def threshold_for(self, decoder):
            return 0.5

        def predict_proba(self, demo, decoder=None):
            return (np.arange(len(demo)) >= 12).astype(float) * 0.9

    with LabelServer(folder) as server:
        server.page.classifier = Certain()
        server.start()
        page = open_page(browser, server)
        assert page.evaluate("document.body.dataset.frame") == "12"  # opened at the suggestion
        assert "calls success from frame 12" in page.text_content("#status")
        page.keyboard.press("Home")
        page.keyboard.press("a")
        wait_saved(page, "demo_0 success from frame 12")
        page.close()
    assert read_demos(folder)[0].success_index == 12


def test_image_folders_get_labels_csv_and_a_kitchen_copy_when_asked(tmp_path):
    root = image_folders(tmp_path / "takes")
    before = files_of(root)
    with LabelServer(root, reorganise_into=tmp_path / "kitchen").start() as server:
        assert call(server, "/api/demo/0/label", {"first_success_frame": 7})[0] == 200
        status, answer = call(server, "/api/demo/1/label", {"never": True})
        assert status == 200 and [demo["labelled"] for demo in answer["demos"]] == [True, True]
    assert (root / "labels.csv").read_text() == "demo,first_success_frame\ntake_0,7\ntake_1,\n"
    takes = read_demos(root)
    assert [demo.success_index for demo in takes] == [7, None] and takes[1].labelled
    assert {name: value for name, value in files_of(root).items() if name in before} == before
    copied = read_demos(tmp_path / "kitchen")
    assert [demo.success_index for demo in copied] == [7, None]
    np.testing.assert_array_equal(copied[0].frames, takes[0].frames)
    assert len(list((tmp_path / "kitchen" / "take_0" / "Success").iterdir())) == 5


def test_a_users_labels_csv_keeps_its_other_rows_and_columns_and_a_copy_of_how_it_was(tmp_path):
    folder = square_videos(tmp_path / "videos")
    written = "demo,first_success_s,first_success_frame,notes\ndemo_2,1.5,,by hand\ndemo_0,,3,old\n"
    (folder / "labels.csv").write_text(written)
    with LabelServer(folder).start() as server:
        assert call(server, "/api/demo/0")[1]["label"]["first_success_frame"] == 3
        assert call(server, "/api/demo/0/label", {"first_success_frame": 9})[0] == 200
        assert call(server, "/api/demo/1/label", {"first_success_frame": 4})[0] == 200
        assert call(server, "/api/demo/1/label", {"first_success_frame": None})[0] == 200  # cleared again
        assert call(server, "/api/demo/0/label", {"first_success_frame": 10})[0] == 200
    assert (folder / "labels.csv").read_text() == ("demo,first_success_s,first_success_frame,notes\n"
                                                   "demo_2,1.5,,by hand\ndemo_0,,10,old\n")
    assert (folder / "labels.csv.orig").read_text() == written  # kept once, before the first change


def test_a_folder_that_cannot_be_written_is_shown_read_only_and_nothing_is_written(tmp_path, browser, monkeypatch):
    folder = square_videos(tmp_path / "videos", count=2)
    before = files_of(folder)
    monkeypatch.setattr(label_folder, "folder_is_writable", lambda path: False)  # root ignores chmod; the probe is the test
    with LabelServer(folder).start() as server:
        page = open_page(browser, server)
        assert "cannot be written" in page.text_content("#read-only")
        assert page.is_disabled("#mark-success")
        page.keyboard.press("s")
        assert call(server, "/api/demo/0/label", {"first_success_frame": 1})[0] == 400
        page.close()
    assert files_of(folder) == before


def test_demos_labelled_another_way_are_shown_not_changed(tmp_path):
    kitchen = tmp_path / "kitchen"
    write_demos([square_demo(0, frames=8, size=32)], kitchen)
    with LabelServer(kitchen).start() as server:
        status, answer = call(server, "/api/demo/0")
        assert status == 200 and "Success/ and Non-success/" in answer["not_editable"]
        assert answer["label"]["first_success_frame"] == 6
        assert call(server, "/api/demo/0/label", {"never": True})[0] == 400
    lerobot = tmp_path / "lerobot"
    write_demos([square_demo(0, frames=8, size=32)], lerobot, format="lerobot")
    with LabelServer(lerobot).start() as server:
        assert "lerobot data set keeps its labels in its own files" in call(server, "/api/state")[1]["read_only"]
        assert call(server, "/api/demo/0/label", {"never": True})[0] == 400
    assert not (lerobot / LOCK_FILE).exists() and not (lerobot / "labels.csv").exists()


def test_a_second_page_on_one_folder_is_refused_and_a_dead_pages_lock_is_taken_over(tmp_path):
    folder = square_videos(tmp_path / "videos", count=1)
    with LabelServer(folder) as first:
        with pytest.raises(DataError, match=f"already open in another labelling page .*{first.url}"):
            LabelServer(folder)
    assert not (folder / LOCK_FILE).exists()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    import socket

    (folder / LOCK_FILE).write_text(json.dumps({"pid": int(dead.stdout), "host": socket.gethostname(), "url": "x"}))
    with LabelServer(folder):
        assert json.loads((folder / LOCK_FILE).read_text())["pid"] == os.getpid()


def test_bad_folders_and_requests_get_clear_answers(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(DataError, match="no demos found"):
        LabelFolder(empty)
    with pytest.raises(DataError, match="no such folder"):
        LabelFolder(tmp_path / "missing")
    folder = square_videos(tmp_path / "videos", count=1)
    with pytest.raises(DataError, match="inside the folder being labelled"):
        LabelFolder(image_folders(tmp_path / "takes"), reorganise_into=tmp_path / "takes" / "out")
    with LabelServer(folder).start() as server:
        assert call(server, "/api/demo/0/label", {"first_success_frame": 99})[1]["error"].endswith("(0 to 29)")
        assert call(server, "/api/demo/0/label", {"first_success_frame": "3"})[0] == 400
        assert call(server, "/api/demo/5")[0] == 400
        assert call(server, "/api/state", headers={"Host": "evil.example:80"})[0] == 403  # DNS rebinding
        request = urllib.request.Request(server.url + "api/demo/0/label", data=b"first_success_frame=3",
                                         headers={"Content-Type": "application/x-www-form-urlencoded"})
        with pytest.raises(urllib.error.HTTPError, match="415"):
            urllib.request.urlopen(request)
        assert server.http.server_address[0] == "127.0.0.1"
    assert not (folder / "labels.csv").exists()


def test_the_command_prints_its_address_serves_and_stops_on_ctrl_c(tmp_path):
    folder = square_videos(tmp_path / "videos", count=1)
    process = subprocess.Popen([sys.executable, "-m", "tasksuccess", "label", str(folder)], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    try:
        lines = [process.stdout.readline() for _ in range(2)]
        assert lines[0].startswith(f"labelling 1 demos in {folder} (video)")
        url = lines[1].split()[1]
        assert url.startswith("http://127.0.0.1:") and (folder / LOCK_FILE).exists()
        with urllib.request.urlopen(url + "api/state") as response:
            assert json.loads(response.read())["demos"][0]["name"] == "demo_0"
    finally:
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=30)
    assert process.returncode == 0 and "stopped" in out and "Traceback" not in err
    assert not (folder / LOCK_FILE).exists()


HOSTILE = ("<img src=x onerror=\"window.pwned=1;fetch('/api/demo/0/label',{method:'POST',headers:"
           "{'Content-Type':'application/json'},body:JSON.stringify({never:true})})\">")
HOSTILE_FILE_NAME = '<img src=x onerror="window.pwned=2">'  # a file name holds no slash, so no fetch path
CONTENT_SECURITY_POLICY = ("default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self'; "
                           "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'")


def test_a_hostile_model_name_and_demo_file_name_are_shown_as_text_and_run_no_script(tmp_path, browser):
    from tasksuccess.demos.synthetic import synthesize
    from tasksuccess.training import fit

    folder = square_videos(tmp_path / "videos", frames=12, names=[HOSTILE_FILE_NAME, "demo_1"])
    fit("fcn", synthesize(3, size=64, seed=0), epochs=1, image_size=64, width=4, folds=2, progress=False,
        seed=0).save(tmp_path / "model")
    description = json.loads((tmp_path / "model" / "model.json").read_text())
    description["training"]["backbone"] = {"name": HOSTILE, "weights": {"source": "random"}}  # in its display name
    (tmp_path / "model" / "model.json").write_text(json.dumps(description))
    before = files_of(folder)
    with LabelServer(folder, model=tmp_path / "model").start() as server:
        assert HOSTILE in server.page.classifier.display_name
        page = browser.new_page()
        response = page.goto(server.url)
        page.wait_for_selector("body[data-ready='1']")
        page.wait_for_function("() => document.getElementById('curve').dataset.drawn === 'curve'")
        page.wait_for_timeout(300)  # time for an injected image's error handler to run, had there been one
        assert page.evaluate("window.pwned") is None and page.query_selector_all("img[src='x']") == []
        assert HOSTILE in page.text_content("#legend") and HOSTILE in page.text_content("#model-name")
        assert HOSTILE_FILE_NAME in page.text_content("#demo-name") and HOSTILE_FILE_NAME in page.text_content("#demos")
        page.close()
    assert files_of(folder) == before  # no label was posted
    assert response.headers["content-security-policy"] == CONTENT_SECURITY_POLICY


def test_every_answer_forbids_inline_scripts_and_other_origins_and_the_page_has_none(tmp_path):
    import re

    folder = square_videos(tmp_path / "videos", count=1, frames=4)
    with LabelServer(folder).start() as server:
        for path in ("/", "/page.js", "/page.css", "/api/state", "/api/demo/0/frame/0", "/api/demo/9", "/nothing"):
            request = urllib.request.Request(server.url.rstrip("/") + path)
            try:
                response = urllib.request.urlopen(request)
            except urllib.error.HTTPError as error:
                response = error
            assert response.headers["Content-Security-Policy"] == CONTENT_SECURITY_POLICY, path
            assert response.headers["X-Content-Type-Options"] == "nosniff", path
            if path == "/":
                html = response.read().decode()
        assert post(server, b"{")[1]["Content-Security-Policy"] == CONTENT_SECURITY_POLICY
    assert "<style" not in html and "style=" not in html and re.findall(r"<script[^>]*>", html) == [
        '<script src="page.js">']
    assert "innerHTML" not in (Path(label_folder.__file__).parent / "page.js").read_text()


@pytest.mark.parametrize("body, says", [
    ({"never": "false"}, "never must be true or false"),
    ({"never": 1}, "never must be true or false"),
    ({"first_success_frame": "3"}, "first_success_frame must be a frame number or null"),
    ({"first_success_frame": 3.0}, "first_success_frame must be a frame number or null"),
    ({"first_success_frame": True}, "first_success_frame must be a frame number or null"),
    ({"first_success_frame": 4, "never": True}, "contradict"),
    ({"first_success_frame": 4, "note": "x"}, "unknown key 'note'"),
    ({}, "a mark gives first_success_frame or never"),
    ([4], "a JSON object"),
    (None, "a JSON object"),
    ({"first_success_frame": -1}, "(0 to 3)"),
    ({"first_success_frame": 10 ** 30}, "(0 to 3)"),
])
def test_marks_of_the_wrong_type_with_unknown_keys_or_contradicting_themselves_are_refused(tmp_path, body, says):
    folder = square_videos(tmp_path / "videos", count=1, frames=4)
    with LabelServer(folder).start() as server:
        status, headers, answer = post(server, json.dumps(body).encode())
        assert status == 400 and says in json.loads(answer)["error"], answer
    assert not (folder / "labels.csv").exists()


@pytest.mark.parametrize("headers, body, status, says", [
    ({"Transfer-Encoding": "chunked", "Content-Length": None}, b'f\r\n{"never": true}\r\n0\r\n\r\n', 411,
     "Content-Length"),
    ({"Content-Length": None}, b"{\"never\": true}", 411, "Content-Length"),
    ({"Content-Length": "-1"}, b"{\"never\": true}", 400, "Content-Length"),
    ({"Content-Length": "fifteen"}, b"{\"never\": true}", 400, "Content-Length"),
    ({"Content-Length": "15", "Transfer-Encoding": "chunked"}, b"{\"never\": true}", 400, "Content-Length"),
    ({"Content-Length": "20000"}, b"{\"never\": true}" + b" " * 19985, 413, "at most"),
    ({"Content-Length": "30"}, b"{\"never\": true}", 400, "shorter than its Content-Length"),
    ({"Content-Length": "3"}, b"{\"n", 400, "not JSON"),
    ({"Content-Length": "2"}, b"\xff\xfe", 400, "not JSON"),
    ({}, b'{"never": true, "never": false}', 400, "gives key 'never' twice"),
    ({"Content-Length": "9000"}, b"[" * 4500 + b"]" * 4500, 400, "not JSON"),
])
def test_a_post_without_a_sound_content_length_or_json_body_is_refused_at_once(tmp_path, headers, body, status, says):
    folder = square_videos(tmp_path / "videos", count=1, frames=4)
    (folder / "labels.csv").write_text("demo,first_success_frame\ndemo_0,2\n")
    before = files_of(folder)
    with LabelServer(folder).start() as server:
        answer = post(server, body, headers, end_body=says == "shorter than its Content-Length")
        assert answer[0] == status and says in json.loads(answer[2])["error"], answer
    assert files_of(folder) == before


def test_a_post_whose_body_stops_coming_is_answered_when_the_timeout_ends(tmp_path, monkeypatch):
    from tasksuccess.label import server as label_server

    monkeypatch.setattr(label_server, "REQUEST_TIMEOUT_S", 0.5)
    folder = square_videos(tmp_path / "videos", count=1, frames=4)
    with LabelServer(folder).start() as server:
        status, _, answer = post(server, b'{"never": true}', {"Content-Length": "30"}, end_body=False)
        assert status == 408 and "did not come within 0.5 s" in json.loads(answer)["error"]
    assert not (folder / "labels.csv").exists()


def test_a_mark_that_will_be_refused_writes_nothing(tmp_path):
    folder = square_videos(tmp_path / "videos", count=2, frames=4)
    with LabelServer(folder).start() as server:
        assert call(server, "/api/demo/0/label", {"first_success_frame": 2})[0] == 200
        with open(folder / "labels.csv", "a") as file:  # the user edits the file while the page runs
            file.write("demo_0,3\n")
        before = files_of(folder)
        status, answer = call(server, "/api/demo/1/label", {"never": True})
        assert status == 400 and "names demo 'demo_0' twice" in answer["error"]
        assert files_of(folder) == before


def test_reorganise_into_a_file_or_a_folder_tasksuccess_did_not_make_is_refused_before_the_page_starts(tmp_path):
    root = image_folders(tmp_path / "takes")
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "theirs").mkdir()
    (tmp_path / "theirs" / "photo.png").write_bytes(b"mine")
    before = files_of(tmp_path)
    with pytest.raises(DataError, match=r"notes.txt: exists and is not a folder; choose another --reorganise"):
        LabelServer(root, reorganise_into=tmp_path / "notes.txt")
    with pytest.raises(DataError, match=r"theirs: holds photo.png, which tasksuccess did not write"):
        LabelServer(root, reorganise_into=tmp_path / "theirs")
    assert files_of(tmp_path) == before and not (root / LOCK_FILE).exists()

    with LabelServer(root, reorganise_into=tmp_path / "kitchen").start() as server:  # its own copies may be replaced
        assert call(server, "/api/demo/0/label", {"first_success_frame": 7})[0] == 200
    with LabelServer(root, reorganise_into=tmp_path / "kitchen").start() as server:
        assert call(server, "/api/demo/0/label", {"first_success_frame": 5})[0] == 200
    assert read_demos(tmp_path / "kitchen")[0].success_index == 5


class Doubtful:
    """A stand-in model of two members: sure of episodes named demo_*, flipping on others, split on 'split'."""

    display_name, decoder, decoder_states = "stand-in", "frame", {}

    def threshold_for(self, decoder):
        return 0.5

    def member_probabilities(self, demo):
        frames = np.arange(len(demo))
        if demo.name.startswith("demo_"):
            return np.full((2, len(demo)), 0.05)
        if demo.name == "split":
            return np.stack([np.full(len(demo), 0.1), np.full(len(demo), 0.7)])  # mean 0.4: no flip, all split
        return np.tile(np.where(frames % 4 < 2, 0.05, 0.95), (2, 1))  # the call flips every two frames

    def predict_proba(self, demo, decoder=None):
        return self.member_probabilities(demo).mean(axis=0)


def test_with_a_model_the_overview_ranks_unlabelled_episodes_by_doubt_with_reasons_and_keeps_that_order(tmp_path):
    folder = square_videos(tmp_path / "rollouts", frames=8, size=32, names=["demo_0", "flipping", "labelled", "split"])
    (folder / "labels.csv").write_text("demo,first_success_frame\nlabelled,3\n")
    with LabelServer(folder, model=Doubtful()).start() as server:
        demos = call(server, "/api/state")[1]["demos"]
        assert [entry["name"] for entry in demos] == ["flipping", "split", "demo_0", "labelled"]
        assert [entry["index"] for entry in demos] == [1, 3, 0, 2]
        assert demos[0]["doubt"] == ("the call flips 2 times; the members disagree on 0% of frames; "
                                     "0% of frames lie near the threshold")
        assert demos[1]["doubt"].startswith("the call never flips; the members disagree on 100% of frames")
        status, answer = call(server, "/api/demo/1/label", {"never": True})
        assert status == 200 and [entry["index"] for entry in answer["demos"]] == [1, 3, 0, 2]  # no jump on a mark
    with LabelServer(folder).start() as server:  # without a model: today's order, no reasons
        demos = call(server, "/api/state")[1]["demos"]
        assert [entry["index"] for entry in demos] == [0, 1, 2, 3] and {entry["doubt"] for entry in demos} == {None}


def test_the_curve_of_a_ranked_episode_comes_from_the_ranking_pass_not_a_second_one(tmp_path):
    class Counting(Doubtful):
        passes = 0

        def member_probabilities(self, demo):
            Counting.passes += 1
            return super().member_probabilities(demo)

    folder = square_videos(tmp_path / "rollouts", frames=8, size=32, names=["demo_0", "flipping", "split"])
    with LabelServer(folder, model=Counting()).start() as server:
        curves = [call(server, f"/api/demo/{index}/curve")[1] for index in range(3)]
    assert Counting.passes == 3  # one pass per episode, while ranking
    flipping = Doubtful().predict_proba(read_demos(folder)[1])
    assert curves[1]["probabilities"] == [round(float(p), 5) for p in flipping]
    assert curves[1]["threshold"] == 0.5 and curves[1]["suggestion"] == 2


def test_the_page_opens_the_most_doubtful_unlabelled_episode_shows_why_and_steps_in_that_order(tmp_path, browser):
    folder = square_videos(tmp_path / "rollouts", frames=8, size=32, names=["demo_0", "flipping", HOSTILE_FILE_NAME, "split"])
    (folder / "labels.csv").write_text("demo,first_success_frame\nflipping,3\n")
    before = files_of(folder)
    with LabelServer(folder, model=Doubtful()).start() as server:
        page = open_page(browser, server)
        assert page.evaluate("document.body.dataset.demo") == "0"  # the hostile name sorts first and flips
        assert page.text_content("#demo-name") == f"{HOSTILE_FILE_NAME} (1 of 4)"
        reason = "the call flips 2 times; the members disagree on 0% of frames; 0% of frames lie near the threshold"
        assert page.text_content("#doubt") == f"the model's doubt: {reason}"
        assert page.text_content("#demos li .doubt") == reason
        assert page.evaluate("window.pwned") is None and page.query_selector_all("img[src='x']") == []
        page.keyboard.press("]")
        page.wait_for_function("() => document.body.dataset.demo === '3'")  # split, the next in the ranking
        assert page.text_content("#demo-name") == "split (2 of 4)"
        page.keyboard.press("[")
        page.wait_for_function("() => document.body.dataset.demo === '0'")
        page.close()
    assert files_of(folder) == before
