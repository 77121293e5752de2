"""Reading a JSON file the user gave us (or a saved model): one line naming the file when it is unreadable."""

from __future__ import annotations

import json
from pathlib import Path

from tasksuccess.core.errors import DataError, TaskSuccessError


def read_json(path: Path, error: type[TaskSuccessError] = DataError, *, want_object: bool = False):
    """The file's JSON value; `error` names the file and the problem when it cannot be read or parsed, and, with
    `want_object`, when it holds something other than a JSON object."""
    try:
        value = json.loads(Path(path).read_bytes().decode("utf-8"))
    except OSError as failure:
        raise error(f"{path}: cannot be read ({failure.strerror or failure})") from None
    except (UnicodeDecodeError, ValueError, RecursionError) as failure:  # ValueError: bad JSON, or an enormous number
        raise error(f"{path}: not valid JSON ({failure})") from None
    if want_object and not isinstance(value, dict):
        raise error(f"{path}: expected a JSON object, got {type(value).__name__}")
    return value
