"""Random JSON bodies, headers and bytes POSTed to the label API: a JSON refusal or the exact mark, nothing else.

One page serves the whole module. Each request goes over a socket with a
timeout, so a server that waits for bytes that never come fails the test instead
of hanging it. After each answer, labels.csv is either as it was or holds exactly
the mark the server accepted, and the page's lock file is as it was written.
"""

from __future__ import annotations

import json

import pytest
from helpers.label_page import post, raw_request
from helpers.videos import square_videos
from hypothesis import event, given, settings
from hypothesis import strategies as st

from tasksuccess.demos.labels_file import END_FRAME, FRAME, read_labels_table
from tasksuccess.label.label_folder import LOCK_FILE
from tasksuccess.label.server import LabelServer

FRAMES = 6
LABEL_PATH = "/api/demo/0/label"


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    folder = square_videos(tmp_path_factory.mktemp("fuzz") / "videos", count=1, frames=FRAMES)
    with LabelServer(folder).start() as server:
        yield server, folder, (folder / LOCK_FILE).read_bytes()


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-(10 ** 30), 10 ** 30) | st.integers(-2, FRAMES + 1)
    | st.floats() | st.text(max_size=8),
    lambda children: st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=8), children, max_size=3),
    max_leaves=8)
mark_values = st.one_of(st.none(), st.booleans(), st.integers(-2, FRAMES + 1), json_values)
marks = st.fixed_dictionaries({}, optional={"first_success_frame": mark_values, "never": mark_values,
                                            "success_ends_frame": mark_values, "note": json_values})
sound_marks = st.one_of(st.fixed_dictionaries({"first_success_frame": st.none() | st.integers(0, FRAMES - 1)}),
                        st.fixed_dictionaries({"first_success_frame": st.integers(0, FRAMES - 1),
                                               "success_ends_frame": st.none() | st.integers(1, FRAMES - 1)}),
                        st.fixed_dictionaries({"never": st.booleans()}))
bodies = st.one_of(
    sound_marks.map(lambda mark: json.dumps(mark).encode()),
    sound_marks.map(lambda mark: json.dumps(mark).encode()),
    marks.map(lambda mark: json.dumps(mark).encode()),
    json_values.map(lambda value: json.dumps(value).encode()),
    st.binary(max_size=64),
    st.sampled_from([b"", b"{", b"NaN", b"[" * 3000 + b"]" * 3000, b'{"never": true, "never": false}',
                     b'{"first_success_frame": 1e400}', b'{"first_success_frame": ' + b"9" * 5000 + b"}",
                     '{"never": true}'.encode("utf-16"), b'\xef\xbb\xbf{"never": true}']))
content_types = st.sampled_from(["application/json; charset=utf-8", "APPLICATION/JSON",
                                 "text/plain", "application/x-www-form-urlencoded", "", None])
header_text = st.text(st.characters(min_codepoint=0x20, max_codepoint=0xFF), max_size=12)  # no CR or LF


@st.composite
def content_lengths(draw, body: bytes) -> str | None:
    return draw(st.one_of(
        st.none(), st.integers(-3, len(body) + 3).map(str),
        st.integers(9_990, 10 ** 20).map(str),
        st.sampled_from([f" {len(body)} ", f"+{len(body)}", f"{len(body)}.0", f"0x{len(body):x}", "", "-0",
                         f"{len(body)}, {len(body)}", "\u00b2", "1e3"]),
        header_text))


@st.composite
def requests(draw) -> tuple[bytes, dict, str]:
    """A body, and the mark's headers and path with up to two of them made odd (all of them odd would hide
    what the server does with each)."""
    body = draw(bodies)
    headers, path = {"Content-Type": "application/json", "Content-Length": str(len(body))}, LABEL_PATH
    odd = draw(st.sets(st.sampled_from(["Content-Type", "Content-Length", "Transfer-Encoding", "other", "path"]),
                       max_size=2))
    if "Content-Type" in odd:
        headers["Content-Type"] = draw(content_types)
    if "Content-Length" in odd:
        headers["Content-Length"] = draw(content_lengths(body))
    if "Transfer-Encoding" in odd:
        headers["Transfer-Encoding"] = draw(st.sampled_from(["chunked", "gzip", "identity"]))
    if "other" in odd:
        headers[draw(st.sampled_from(["X-Odd", "Expect", "Content-Encoding", "Connection"]))] = draw(header_text)
    if "path" in odd:
        path = draw(st.sampled_from(["/api/demo/1/label", "/api/demo/-1/label", "/api/demo/x/label",
                                     "/api/demo/\u00b2/label", "/api/demo/0/labels", "/api/state", "/"]))
    return body, headers, path


def demo_row(folder) -> tuple[str, str] | None:
    """demo_0's first_success_frame and success_ends_frame cells in labels.csv ('': never succeeds, or to the end),
    or None without a row or a file."""
    table = read_labels_table(folder) or {}
    return (table["demo_0"].value, table["demo_0"].end_value) if "demo_0" in table else None


def row_of(label: dict) -> tuple[str, str] | None:
    if label["never"]:
        return "", ""
    if label["first_success_frame"] is None:
        return None
    end = label["success_ends_frame"]
    return str(label["first_success_frame"]), "" if end is None else str(end)


@settings(max_examples=100, derandomize=True, deadline=None, database=None)
@given(requests())
def test_the_label_api_answers_every_request_with_a_json_refusal_or_the_exact_mark(served, request):
    server, folder, lock = served
    body, headers, path = request
    labels = folder / "labels.csv"
    before = labels.read_bytes() if labels.exists() else None

    status, answer_headers, answer = post(server, body, headers, path)  # a hang is a socket timeout here

    event(f"status {status}")
    assert status < 500, (status, answer)
    assert answer_headers["Content-Type"] == "application/json"
    assert "Content-Security-Policy" in answer_headers
    data = json.loads(answer)
    assert (folder / LOCK_FILE).read_bytes() == lock
    if status != 200:
        assert isinstance(data["error"], str) and data["error"] and "\n" not in data["error"]
        assert (labels.read_bytes() if labels.exists() else None) == before
        return
    assert path == LABEL_PATH and headers["Content-Type"].split(";")[0] == "application/json"
    sent = json.loads(body[:int(headers["Content-Length"])])  # what the server read, as the standard says
    assert isinstance(sent, dict) and sent and set(sent) <= {"first_success_frame", "success_ends_frame", "never"}
    never, frame, end = sent.get("never", False), sent.get("first_success_frame"), sent.get("success_ends_frame")
    assert type(never) is bool and (frame is None or type(frame) is int) and not (never and frame is not None)
    assert end is None or (type(end) is int and frame is not None and frame < end < FRAMES)
    label = data["label"]
    assert label == {"first_success_frame": frame, "success_ends_frame": end, "never": never,
                     "labelled": never or frame is not None}
    assert labels.read_text().splitlines()[0] == f"demo,{FRAME}" + ("" if end is None else f",{END_FRAME}")
    assert demo_row(folder) == row_of(label)


@settings(max_examples=50, derandomize=True, deadline=None, database=None)
@given(st.binary(max_size=300))
def test_raw_bytes_after_the_request_line_get_a_json_answer_and_change_nothing(served, raw):
    server, folder, lock = served
    labels = folder / "labels.csv"
    before = labels.read_bytes() if labels.exists() else None
    status, answer_headers, answer = raw_request(server, f"POST {LABEL_PATH} HTTP/1.1\r\n".encode() + raw, timeout=15)
    assert status < 500 and answer_headers["Content-Type"] == "application/json", (status, answer)
    assert json.loads(answer)
    assert (labels.read_bytes() if labels.exists() else None) == before and (folder / LOCK_FILE).read_bytes() == lock
