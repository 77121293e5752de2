"""Requests to the labelling page's server (as JSON or byte for byte), its page in a browser, its folder's files."""

from __future__ import annotations

import hashlib
import json
import socket
import urllib.error
import urllib.request
from pathlib import Path

from tasksuccess.label.server import LabelServer


def files_of(folder: Path) -> dict[str, tuple[str, int]]:
    """Every file under `folder`: its content digest and modification time."""
    return {str(path.relative_to(folder)): (hashlib.sha256(path.read_bytes()).hexdigest(), path.stat().st_mtime_ns)
            for path in sorted(folder.rglob("*")) if path.is_file()}


def call(server: LabelServer, path: str, body: dict | None = None, headers: dict | None = None):
    """(status, JSON answer) of one request to the page's server."""
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(server.url.rstrip("/") + path, data=data, headers={
        **({"Content-Type": "application/json"} if body is not None else {}), **(headers or {})})
    try:
        with urllib.request.urlopen(request) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as error:
        return error.code, json.loads(error.read())


def raw_request(server: LabelServer, request: bytes, end_body: bool = True, timeout: float = 10):
    """(status, headers, body) of one request written byte for byte; the socket's timeout catches a hang.

    With `end_body` the request ends where its bytes do, whatever its Content-Length claims; without it the
    connection stays open, as a browser's does, so a server that waits for more bytes hangs.
    """
    with socket.create_connection((server.http.server_address[0], server.port), timeout=timeout) as connection:
        connection.sendall(request)
        if end_body:
            connection.shutdown(socket.SHUT_WR)
        answer = b""
        while chunk := connection.recv(65536):
            answer += chunk
    head, _, body = answer.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    headers = dict(line.split(": ", 1) for line in lines[1:])
    return int(lines[0].split()[1]), headers, body


def post(server: LabelServer, body: bytes, headers: dict | None = None, path: str = "/api/demo/0/label",
         end_body: bool = True):
    """A POST to the label API with these headers, Host, a JSON Content-Type and the body's Content-Length unless
    given (a header given as None is left out)."""
    headers = {"Host": f"127.0.0.1:{server.port}", "Content-Type": "application/json",
               "Content-Length": str(len(body)), **(headers or {})}
    head = f"POST {path} HTTP/1.1\r\n" + "".join(f"{name}: {value}\r\n" for name, value in headers.items()
                                                   if value is not None)
    return raw_request(server, head.encode("latin-1") + b"\r\n" + body, end_body, timeout=5)


def open_page(browser, server: LabelServer):
    """The page in a new browser tab, once its script says it is ready."""
    page = browser.new_page(viewport={"width": 1200, "height": 900})
    page.goto(server.url)
    page.wait_for_selector("body[data-ready='1']")
    return page


def wait_saved(page, text: str) -> None:
    """Wait until the page's status line says this mark was saved."""
    page.wait_for_function("text => document.getElementById('status').textContent === text", arg=f"saved: {text}")
