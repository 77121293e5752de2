"""Debian's headless Chromium, for the tests that open a page in a real browser."""

from __future__ import annotations

import shutil

import pytest


def chromium_path() -> str:
    """The Chromium on PATH; the test is skipped where there is none."""
    for name in ("chromium", "chromium-headless-shell", "chromium-browser"):
        if shutil.which(name):
            return shutil.which(name)
    pytest.skip("no headless Chromium: install Debian's chromium package (make test installs it)")
