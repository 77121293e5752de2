"""The label page's second mark, where success ends (a rollout that undoes the task): its API and its page."""

from __future__ import annotations

import json

import pytest
from helpers.images import image_folders
from helpers.label_page import call, files_of, open_page, post, wait_saved
from helpers.videos import square_videos

from tasksuccess.demos import read_demos
from tasksuccess.label.server import LabelServer


def test_an_end_is_written_shown_and_cleared_through_the_api(tmp_path):
    folder = square_videos(tmp_path / "videos", count=2, frames=10)
    with LabelServer(folder).start() as server:
        status, answer = call(server, "/api/demo/0/label", {"first_success_frame": 3, "success_ends_frame": 7})
        assert status == 200 and answer["label"] == {"first_success_frame": 3, "success_ends_frame": 7,
                                                     "never": False, "labelled": True}
        assert answer["demos"][0]["label"]["success_ends_frame"] == 7 and answer["demos"][1]["label"] is None
        assert (folder / "labels.csv").read_text() == "demo,first_success_frame,success_ends_frame\ndemo_0,3,7\n"
        assert read_demos(folder)[0].success.tolist() == [False] * 3 + [True] * 4 + [False] * 3
        assert call(server, "/api/demo/1/label", {"never": True, "success_ends_frame": None})[0] == 200
        assert call(server, "/api/demo/0/label", {"first_success_frame": 3})[0] == 200  # the end cleared
        assert (folder / "labels.csv").read_text() == "demo,first_success_frame\ndemo_0,3\ndemo_1,\n"
    (folder / "labels.csv").write_text("demo,first_success_frame,success_ends_frame\ndemo_0,2,5\n")
    with LabelServer(folder).start() as server:  # an end the user wrote is shown before and after the demo opens
        assert call(server, "/api/state")[1]["demos"][0]["label"]["success_ends_frame"] == 5
        assert call(server, "/api/demo/0")[1]["label"]["success_ends_frame"] == 5


@pytest.mark.parametrize("body, says", [
    ({"first_success_frame": 3, "success_ends_frame": "7"}, "success_ends_frame must be a frame number or null"),
    ({"first_success_frame": 3, "success_ends_frame": 7.0}, "success_ends_frame must be a frame number or null"),
    ({"first_success_frame": 3, "success_ends_frame": True}, "success_ends_frame must be a frame number or null"),
    ({"never": True, "success_ends_frame": 7}, "success_ends_frame 7 and never true contradict"),
    ({"success_ends_frame": 7}, "success_ends_frame 7 ends a success that has no first_success_frame"),
    ({"first_success_frame": None, "success_ends_frame": 7}, "ends a success that has no first_success_frame"),
    ({"first_success_frame": 3, "success_ends_frame": 3}, "success_ends_frame 3 is at or before first_success_frame 3"),
    ({"first_success_frame": 3, "success_ends_frame": 1}, "success_ends_frame 1 is at or before first_success_frame 3"),
    ({"first_success_frame": 3, "success_ends_frame": 10}, "success_ends_frame 10 is not in the demo (4 to 9"),
    ({"first_success_frame": 3, "success_ends_frame": 10 ** 30}, "is not in the demo (4 to 9"),
])
def test_an_end_of_the_wrong_type_or_out_of_place_is_refused_and_nothing_is_written(tmp_path, body, says):
    folder = square_videos(tmp_path / "videos", count=1, frames=10)
    (folder / "labels.csv").write_text("demo,first_success_frame,success_ends_frame\ndemo_0,2,5\n")
    before = files_of(folder)
    with LabelServer(folder).start() as server:
        status, _, answer = post(server, json.dumps(body).encode())
        assert status == 400 and says in json.loads(answer)["error"], answer
    assert files_of(folder) == before


def test_the_kitchen_copy_puts_the_frames_after_the_end_back_in_non_success(tmp_path):
    root = image_folders(tmp_path / "takes", count=1)
    with LabelServer(root, reorganise_into=tmp_path / "kitchen").start() as server:
        assert call(server, "/api/demo/0/label", {"first_success_frame": 4, "success_ends_frame": 9})[0] == 200
    assert read_demos(tmp_path / "kitchen")[0].success.tolist() == [False] * 4 + [True] * 5 + [False] * 3
    assert len(list((tmp_path / "kitchen" / "take_0" / "Success").iterdir())) == 5


SPAN_PIXELS = """([from, to]) => {
    const canvas = document.getElementById('curve'), pad = 6;
    const frames = Number(document.getElementById('scrubber').max) + 1;
    const x = (index) => Math.round(pad + (canvas.width - 2 * pad) * index / (frames - 1));
    const alpha = (index) => canvas.getContext('2d').getImageData(x(index), 2, 1, 1).data[3];
    return [alpha(from), alpha(to)];
}"""


def test_a_start_and_an_end_marked_on_the_page_reach_labels_csv_and_the_span_is_drawn_between_them(tmp_path, browser):
    folder = square_videos(tmp_path / "videos", count=1, frames=30)
    with LabelServer(folder).start() as server:
        page = open_page(browser, server)
        assert page.is_disabled("#mark-end")  # no start yet: nothing to end
        page.keyboard.press("e")
        assert not (folder / "labels.csv").exists()
        page.fill("#jump", "12")
        page.press("#jump", "Enter")
        page.keyboard.press("s")
        wait_saved(page, "demo_0 success from frame 12")
        page.fill("#jump", "20")
        page.press("#jump", "Enter")
        page.keyboard.press("e")
        wait_saved(page, "demo_0 success from frame 12 until frame 20")
        assert page.text_content("#label-text") == "success from frame 12 until frame 20"
        assert page.text_content("#demos li .span") == "12\u201320"
        strip = {figure.text_content(): "success" in figure.get_attribute("class")
                 for figure in page.query_selector_all("#filmstrip figure")}
        assert strip == {str(index): index < 20 for index in range(16, 25)}
        inside, after = page.evaluate(SPAN_PIXELS, [15, 25])
        assert inside > 0 and after == 0  # the success span stops at the end, not at the last frame
        assert (folder / "labels.csv").read_text() == "demo,first_success_frame,success_ends_frame\ndemo_0,12,20\n"
        page.keyboard.press("l")
        wait_saved(page, "demo_0 success from frame 12")
        assert page.evaluate(SPAN_PIXELS, [15, 25])[1] > 0
        page.close()
    assert (folder / "labels.csv").read_text() == "demo,first_success_frame\ndemo_0,12\n"
