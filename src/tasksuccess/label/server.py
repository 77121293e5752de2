"""`tasksuccess label DIR`: a web page on this machine for saying where success starts in each demo (and ends).

The page (page.html beside this file) is served on 127.0.0.1 only, from the
standard library's HTTP server: no account, no network, nothing to install. It
asks for one frame at a time as JPEG, so long videos scrub as fast as they
decode once. With a model it also draws the model's P(success) under the frames
and suggests the first frame the model calls success, so the next demos start
from a guess, and it lists first the unlabelled episodes the model is least sure
of (label/ranking.py), each with the reason, so that labelling a few rollouts
corrects it the most.

Names on the page come from files someone else may have written (a shared
model's model.json, a demo's file name), so the page puts them in as text, never
as HTML, and every answer carries a Content-Security-Policy that runs only the
page's own script file (page.js): a name that holds a script shows as text and
runs nothing. Requests whose Host is not this page's (a DNS-rebinding page
elsewhere) are refused, and a mark must come as a JSON object of a stated size
and shape, which a form on another site cannot send: anything else is refused
whole before anything is written.
"""

from __future__ import annotations

import io
import json
import reprlib
import sys
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from urllib.parse import parse_qs, urlparse

import numpy as np

from tasksuccess.core.errors import DataError, TaskSuccessError
from tasksuccess.label.label_folder import LabelFolder
from tasksuccess.label.ranking import rank_episodes
from tasksuccess.core.progress import progress_bar

HOST = "127.0.0.1"
THUMBNAIL_HEIGHT = 72
JPEG_QUALITY = 88
MARK_KEYS = ("first_success_frame", "success_ends_frame", "never")
MAX_BODY_BYTES = 10_000  # a mark is a few dozen bytes
REQUEST_TIMEOUT_S = 10  # a connection that stops sending is dropped, not waited on forever
SECURITY_HEADERS = {
    "Content-Security-Policy": "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self'; "
                               "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'",
    "X-Content-Type-Options": "nosniff",
}
STATIC_FILES = {"page.html": "text/html; charset=utf-8", "page.js": "text/javascript; charset=utf-8",
                "page.css": "text/css; charset=utf-8"}


class RequestRefused(Exception):
    """A request refused with HTTP `status` (411, 413...) before its body is read."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


def demo_index(text: str) -> int:
    """A demo number from a URL: plain digits only (int() would also take '+1', ' 1' or other scripts' digits)."""
    if not (text.isascii() and text.isdigit()):
        raise DataError(f"no demo {text!r}; demos are numbered from 0")
    return int(text)


def parse_mark(body) -> tuple[int | None, bool, int | None]:
    """(first_success_frame, never, success_ends_frame) of a mark's JSON body; any other shape is refused, not guessed.

    Where the end lies against the start and the demo's frames is checked by LabelFolder.mark, which knows the demo.
    """
    if not isinstance(body, dict):
        raise DataError('a mark is a JSON object, e.g. {"first_success_frame": 12} or {"never": true}; '
                        f"got {reprlib.repr(body)}")
    unknown = sorted(set(body) - set(MARK_KEYS))
    if unknown:
        raise DataError(f"unknown key {reprlib.repr(unknown[0])} in a mark; it has first_success_frame, "
                        "success_ends_frame or never")
    if not body:
        raise DataError("a mark gives first_success_frame or never; an empty object says neither")
    frame, never, end = body.get("first_success_frame"), body.get("never", False), body.get("success_ends_frame")
    for key, value in (("first_success_frame", frame), ("success_ends_frame", end)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
            raise DataError(f"{key} must be a frame number or null, got {reprlib.repr(value)}")
    if not isinstance(never, bool):
        raise DataError(f"never must be true or false, got {reprlib.repr(never)}")
    if never and frame is not None:
        raise DataError(f"a mark with first_success_frame {frame} and never true contradicts itself; send one")
    return frame, never, end


def _object_without_repeated_keys(pairs: list[tuple[str, object]]) -> dict:
    """A JSON object whose keys are all different: {"never": true, "never": false} is refused, not read as false."""
    seen = set()
    for key, _ in pairs:
        if key in seen:
            raise DataError(f"the body gives key {reprlib.repr(key)} twice; give each once")
        seen.add(key)
    return dict(pairs)


class LabelPage:
    """The page's data: a `LabelFolder` and, optionally, a classifier whose curve it shows.

    `rank_by_doubt` orders the list once, when the page starts: the episodes unlabelled then, most doubtful first,
    and those labelled then after them. The order stays while the page runs, so a mark does not move the list.
    """

    def __init__(self, folder: LabelFolder, classifier=None) -> None:
        self.folder = folder
        self.classifier = classifier
        self.lock = threading.Lock()  # one decode or write at a time; the page asks for frames in parallel
        self.curves: dict[int, dict] = {}
        self.order = list(range(len(folder.entries)))
        self.doubts: dict[int, str] = {}  # demo index -> why the ranking put it where it is

    def rank_by_doubt(self, progress: bool = True) -> None:
        """Order the episodes by the model's doubt (label/ranking.py), one pass of the model over each."""
        entries = self.folder.entries
        episodes = progress_bar((entry.load(None) for entry in entries), total=len(entries), unit="episode",
                                desc="Ranking the episodes by the model's doubt", enabled=progress)
        ranked = rank_episodes(self.classifier, episodes)
        labelled = {row["index"] for row in self.folder.overview() if row["labelled"]}
        self.order = ([doubt.index for doubt in ranked if doubt.index not in labelled]
                      + [doubt.index for doubt in ranked if doubt.index in labelled])
        self.doubts = {doubt.index: doubt.reason for doubt in ranked}
        self.curves = {doubt.index: self._curve_of(doubt.decoded) for doubt in ranked}

    def overview(self) -> list[dict]:
        """The folder's overview in the page's order, each row with the ranking's reason (None without a model)."""
        rows = self.folder.overview()
        return [{**rows[index], "doubt": self.doubts.get(index)} for index in self.order]

    def state(self) -> dict:
        with self.lock:
            model = None
            if self.classifier is not None:
                model = {"name": self.classifier.display_name,
                         "threshold": self.classifier.threshold_for(self.classifier.decoder)}
            return {"folder": str(self.folder.folder), "format": self.folder.format, "read_only": self.folder.read_only,
                    "demos": self.overview(), "model": model}

    def demo(self, index: int) -> dict:
        with self.lock:
            demo = self.folder.demo(index)
            return {"index": index, "name": demo.name, "frames": len(demo), "fps": demo.fps,
                    "times": [round(float(time), 4) for time in demo.frame_times],
                    "label": self.folder.labels[index].as_json(), "not_editable": self.folder.why_not_editable(index)}

    def frame_jpeg(self, index: int, frame: int, thumbnail: bool) -> bytes:
        from PIL import Image

        with self.lock:
            demo = self.folder.demo(index)
            if not 0 <= frame < len(demo):
                raise DataError(f"{demo.name}: no frame {frame} (it has {len(demo)})")
            image = Image.fromarray(demo.frames[frame])
        if thumbnail:
            image = image.resize((max(1, round(image.width * THUMBNAIL_HEIGHT / image.height)), THUMBNAIL_HEIGHT))
        buffer = io.BytesIO()
        image.save(buffer, format="JPEG", quality=JPEG_QUALITY)
        return buffer.getvalue()

    def curve(self, index: int) -> dict:
        """The model's P(success) per frame, its threshold and the first frame it calls success."""
        if self.classifier is None:
            return {"probabilities": None}
        with self.lock:
            if index not in self.curves:
                demo = self.folder.demo(index)
                self.curves[index] = self._curve_of(self.classifier.predict_proba(demo, decoder=self.classifier.decoder))
            return self.curves[index]

    def _curve_of(self, probabilities) -> dict:
        """The page's curve of decoded P(success) per frame: the values, the threshold, the first frame called."""
        probabilities = np.asarray(probabilities, dtype=float)
        threshold = self.classifier.threshold_for(self.classifier.decoder)
        called = np.flatnonzero(probabilities >= threshold)
        return {"probabilities": [round(float(p), 5) for p in probabilities], "threshold": threshold,
                "suggestion": int(called[0]) if len(called) else None}

    def mark(self, index: int, body) -> dict:
        frame, never, end = parse_mark(body)
        with self.lock:
            label = self.folder.mark(index, frame, never=never, success_ends_frame=end)
            return {"label": label.as_json(), "demos": self.overview()}


class PageHandler(BaseHTTPRequestHandler):
    """One request to the page; `handler_for` binds it to a page and the Host names it answers."""

    page: LabelPage
    allowed_hosts: frozenset[str] = frozenset()
    files = {name: resources.files("tasksuccess.label").joinpath(name).read_bytes() for name in STATIC_FILES}
    server_version = "tasksuccess-label"

    def log_message(self, format, *args) -> None:  # the terminal shows the URL and errors, not every frame
        pass

    def end_headers(self) -> None:
        for name, value in SECURITY_HEADERS.items():
            self.send_header(name, value)
        super().end_headers()

    def send_error(self, code: int, message: str | None = None, explain: str | None = None) -> None:
        """The standard library's own refusals (a malformed request line, an unknown method) as JSON too."""
        self.close_connection = True
        self._json({"error": message or HTTPStatus(code).phrase}, code)

    def _send(self, status: int, body: bytes, content_type: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, data, status: int = HTTPStatus.OK) -> None:
        self._send(status, json.dumps(data).encode(), "application/json")

    def _refused(self) -> bool:
        if self.headers.get("Host") not in self.allowed_hosts:
            self._json({"error": "this page answers only on its own address"}, HTTPStatus.FORBIDDEN)
            return True
        return False

    def _answer(self, work) -> None:
        try:
            work()
        except RequestRefused as error:
            self.close_connection = True
            self._json({"error": str(error)}, error.status)
        except TaskSuccessError as error:
            self._json({"error": str(error)}, HTTPStatus.BAD_REQUEST)
        except (ValueError, IndexError) as error:
            self._json({"error": f"bad request ({error})"}, HTTPStatus.BAD_REQUEST)

    def do_GET(self) -> None:  # noqa: N802 - the standard library's name
        if self._refused():
            return
        url = urlparse(self.path)
        parts = [part for part in url.path.split("/") if part]

        def work():
            if not parts:
                self._send(HTTPStatus.OK, self.files["page.html"], STATIC_FILES["page.html"])
            elif len(parts) == 1 and parts[0] in self.files:
                self._send(HTTPStatus.OK, self.files[parts[0]], STATIC_FILES[parts[0]])
            elif parts == ["favicon.ico"]:
                self._send(HTTPStatus.NO_CONTENT, b"", "image/x-icon")
            elif parts == ["api", "state"]:
                self._json(self.page.state())
            elif len(parts) == 3 and parts[:2] == ["api", "demo"]:
                self._json(self.page.demo(demo_index(parts[2])))
            elif len(parts) == 4 and parts[:2] == ["api", "demo"] and parts[3] == "curve":
                self._json(self.page.curve(demo_index(parts[2])))
            elif len(parts) == 5 and parts[:2] == ["api", "demo"] and parts[3] == "frame":
                thumbnail = parse_qs(url.query).get("thumbnail") == ["1"]
                jpeg = self.page.frame_jpeg(demo_index(parts[2]), int(parts[4]), thumbnail)
                self._send(HTTPStatus.OK, jpeg, "image/jpeg")
            else:
                self._json({"error": f"no page {url.path}"}, HTTPStatus.NOT_FOUND)

        self._answer(work)

    def do_POST(self) -> None:  # noqa: N802
        if self._refused():
            return
        parts = [part for part in urlparse(self.path).path.split("/") if part]

        def work():
            if not (len(parts) == 4 and parts[:2] == ["api", "demo"] and parts[3] == "label"):
                raise RequestRefused(HTTPStatus.NOT_FOUND, "no such action")
            if self.headers.get("Content-Type", "").split(";")[0].strip() != "application/json":
                raise RequestRefused(HTTPStatus.UNSUPPORTED_MEDIA_TYPE, "marks are sent as application/json")
            body = self._json_body()
            self._json(self.page.mark(demo_index(parts[2]), body))

        self._answer(work)

    def _json_body(self):
        """The body as JSON, read by a Content-Length checked first (a chunked or oversized body is not read)."""
        lengths = self.headers.get_all("Content-Length") or []
        if "Transfer-Encoding" in self.headers and lengths:
            raise RequestRefused(HTTPStatus.BAD_REQUEST, "a body with both Transfer-Encoding and Content-Length "
                                                         "is ambiguous; send a Content-Length only")
        if not lengths:
            raise RequestRefused(HTTPStatus.LENGTH_REQUIRED, "a mark needs a Content-Length (chunked bodies are "
                                                             "not read)")
        text = lengths[0].strip()
        if len(lengths) > 1 or not (text.isascii() and text.isdigit()):
            raise RequestRefused(HTTPStatus.BAD_REQUEST, f"Content-Length must be one byte count, got "
                                                         f"{reprlib.repr(', '.join(lengths))}")
        length = int(text)
        if length > MAX_BODY_BYTES:
            raise RequestRefused(HTTPStatus.REQUEST_ENTITY_TOO_LARGE,
                                 f"a mark's body is at most {MAX_BODY_BYTES} bytes; this one says {length}")
        try:
            raw = self.rfile.read(length)
        except TimeoutError:
            raise RequestRefused(HTTPStatus.REQUEST_TIMEOUT, f"the body did not come within "
                                                             f"{REQUEST_TIMEOUT_S} s") from None
        if len(raw) < length:
            raise RequestRefused(HTTPStatus.BAD_REQUEST, f"the body is shorter than its Content-Length "
                                                         f"({len(raw)} of {length} bytes)")
        try:
            return json.loads(raw, object_pairs_hook=_object_without_repeated_keys)
        except TaskSuccessError:
            raise
        except (ValueError, RecursionError) as error:
            raise DataError(f"the body is not JSON that can be read ({error})") from None


def handler_for(page: LabelPage, allowed_hosts: set[str]) -> type[PageHandler]:
    return type("Handler", (PageHandler,), {"page": page, "allowed_hosts": frozenset(allowed_hosts),
                                            "timeout": REQUEST_TIMEOUT_S})


class _Server(ThreadingHTTPServer):
    daemon_threads = True

    def handle_error(self, request, client_address) -> None:
        """A browser drops a frame's request when the next frame is asked for first: not an error to print."""
        if not isinstance(sys.exc_info()[1], ConnectionError):
            super().handle_error(request, client_address)


class LabelServer:
    """The page served on 127.0.0.1:`port` (0: a free port); `url` says where. Use as a context manager."""

    def __init__(self, folder: str | Path, model=None, port: int = 0, format: str = "auto",
                 reorganise_into: str | Path | None = None, progress: bool = True) -> None:
        from tasksuccess.scoring.loading import load

        self.label_folder = LabelFolder(folder, format=format, reorganise_into=reorganise_into)
        classifier = load(model) if isinstance(model, (str, Path)) else model  # a saved model's folder, or a model
        self.page = LabelPage(self.label_folder, classifier)
        try:
            self.http = _Server((HOST, port), None)
        except OSError as error:
            raise DataError(f"cannot serve the labelling page on {HOST}:{port} ({error.strerror or error}); "
                            "try another --port, or leave it out for a free one") from None
        self.port = self.http.server_address[1]
        self.url = f"http://{HOST}:{self.port}/"
        self.http.RequestHandlerClass = handler_for(self.page, {f"{HOST}:{self.port}", f"localhost:{self.port}"})
        self._thread: threading.Thread | None = None
        try:
            self.label_folder.open(self.url)
            if classifier is not None:  # after the lock: a folder open in another page is refused before this work
                self.page.rank_by_doubt(progress)
        except BaseException:
            self.label_folder.close()
            self.http.server_close()
            raise

    def serve_forever(self) -> None:
        self.http.serve_forever()

    def start(self) -> LabelServer:
        """Serve from a background thread (tests, notebooks)."""
        self._thread = threading.Thread(target=self.http.serve_forever, daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        if self._thread is not None:
            self.http.shutdown()
            self._thread.join()
            self._thread = None
        self.http.server_close()
        self.label_folder.close()

    def __enter__(self) -> LabelServer:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()
