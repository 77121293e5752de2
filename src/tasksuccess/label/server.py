"""`tasksuccess label DIR`: a web page on this machine for saying where success starts in each demo.

The page (page.html beside this file) is served on 127.0.0.1 only, from the
standard library's HTTP server: no account, no network, nothing to install. It
asks for one frame at a time as JPEG, so long videos scrub as fast as they
decode once. With a model it also draws the model's P(success) under the frames
and suggests the first frame the model calls success, so the next demos start
from a guess. Requests whose Host is not this page's (a DNS-rebinding page
elsewhere) are refused, and marks must come as JSON, which a form on another
site cannot send.
"""

from __future__ import annotations

import io
import json
import sys
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from urllib.parse import parse_qs, urlparse

import numpy as np

from tasksuccess.errors import DataError, TaskSuccessError
from tasksuccess.label.label_folder import LabelFolder

HOST = "127.0.0.1"
THUMBNAIL_HEIGHT = 72
JPEG_QUALITY = 88


class LabelPage:
    """The page's data: a `LabelFolder` and, optionally, a classifier whose curve it shows."""

    def __init__(self, folder: LabelFolder, classifier=None) -> None:
        self.folder = folder
        self.classifier = classifier
        self.lock = threading.Lock()  # one decode or write at a time; the page asks for frames in parallel
        self.curves: dict[int, dict] = {}

    def state(self) -> dict:
        with self.lock:
            model = None
            if self.classifier is not None:
                model = {"name": self.classifier.display_name,
                         "threshold": self.classifier.threshold_for(self.classifier.decoder)}
            return {"folder": str(self.folder.folder), "format": self.folder.format, "read_only": self.folder.read_only,
                    "demos": self.folder.overview(), "model": model}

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
                decoder = self.classifier.decoder
                probabilities = np.asarray(self.classifier.predict_proba(demo, decoder=decoder), dtype=float)
                threshold = self.classifier.threshold_for(decoder)
                called = np.flatnonzero(probabilities >= threshold)
                self.curves[index] = {"probabilities": [round(float(p), 5) for p in probabilities],
                                      "threshold": threshold,
                                      "suggestion": int(called[0]) if len(called) else None}
            return self.curves[index]

    def mark(self, index: int, body: dict) -> dict:
        frame, never = body.get("first_success_frame"), bool(body.get("never", False))
        if frame is not None and (isinstance(frame, bool) or not isinstance(frame, int)):
            raise DataError(f"first_success_frame must be a frame number or null, got {frame!r}")
        with self.lock:
            label = self.folder.mark(index, frame, never=never)
            return {"label": label.as_json(), "demos": self.folder.overview()}


def _handler(page: LabelPage, allowed_hosts: set[str]):
    html = resources.files("tasksuccess.label").joinpath("page.html").read_bytes()

    class Handler(BaseHTTPRequestHandler):
        server_version = "tasksuccess-label"

        def log_message(self, format, *args) -> None:  # the terminal shows the URL and errors, not every frame
            pass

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
            if self.headers.get("Host") not in allowed_hosts:
                self._json({"error": "this page answers only on its own address"}, HTTPStatus.FORBIDDEN)
                return True
            return False

        def _answer(self, work) -> None:
            try:
                work()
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
                    self._send(HTTPStatus.OK, html, "text/html; charset=utf-8")
                elif parts == ["favicon.ico"]:
                    self._send(HTTPStatus.NO_CONTENT, b"", "image/x-icon")
                elif parts == ["api", "state"]:
                    self._json(page.state())
                elif len(parts) == 3 and parts[:2] == ["api", "demo"]:
                    self._json(page.demo(int(parts[2])))
                elif len(parts) == 4 and parts[:2] == ["api", "demo"] and parts[3] == "curve":
                    self._json(page.curve(int(parts[2])))
                elif len(parts) == 5 and parts[:2] == ["api", "demo"] and parts[3] == "frame":
                    thumbnail = parse_qs(url.query).get("thumbnail") == ["1"]
                    self._send(HTTPStatus.OK, page.frame_jpeg(int(parts[2]), int(parts[4]), thumbnail), "image/jpeg")
                else:
                    self._json({"error": f"no page {url.path}"}, HTTPStatus.NOT_FOUND)

            self._answer(work)

        def do_POST(self) -> None:  # noqa: N802
            if self._refused():
                return
            parts = [part for part in urlparse(self.path).path.split("/") if part]
            if not (len(parts) == 4 and parts[:2] == ["api", "demo"] and parts[3] == "label"):
                self._json({"error": "no such action"}, HTTPStatus.NOT_FOUND)
                return
            if self.headers.get("Content-Type", "").split(";")[0].strip() != "application/json":
                self._json({"error": "marks are sent as application/json"}, HTTPStatus.UNSUPPORTED_MEDIA_TYPE)
                return

            def work():
                length = int(self.headers.get("Content-Length") or 0)
                body = json.loads(self.rfile.read(min(length, 10_000)) or b"{}")
                if not isinstance(body, dict):
                    raise ValueError("the body must be a JSON object")
                self._json(page.mark(int(parts[2]), body))

            self._answer(work)

    return Handler


class _Server(ThreadingHTTPServer):
    daemon_threads = True

    def handle_error(self, request, client_address) -> None:
        """A browser drops a frame's request when the next frame is asked for first: not an error to print."""
        if not isinstance(sys.exc_info()[1], ConnectionError):
            super().handle_error(request, client_address)


class LabelServer:
    """The page served on 127.0.0.1:`port` (0: a free port); `url` says where. Use as a context manager."""

    def __init__(self, folder: str | Path, model=None, port: int = 0, format: str = "auto",
                 reorganise_into: str | Path | None = None) -> None:
        from tasksuccess.classifier import SuccessClassifier, load

        self.label_folder = LabelFolder(folder, format=format, reorganise_into=reorganise_into)
        classifier = model if isinstance(model, SuccessClassifier) or model is None else load(model)
        self.page = LabelPage(self.label_folder, classifier)
        try:
            self.http = _Server((HOST, port), None)
        except OSError as error:
            raise DataError(f"cannot serve the labelling page on {HOST}:{port} ({error.strerror or error}); "
                            "try another --port, or leave it out for a free one") from None
        self.port = self.http.server_address[1]
        self.url = f"http://{HOST}:{self.port}/"
        self.http.RequestHandlerClass = _handler(self.page, {f"{HOST}:{self.port}", f"localhost:{self.port}"})
        self._thread: threading.Thread | None = None
        try:
            self.label_folder.open(self.url)
        except BaseException:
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
