"""Files the tests write and compare: CSV rows, and the digest of every file under a folder."""

from __future__ import annotations

import csv
import hashlib
from pathlib import Path


def write_csv(path: Path, rows: list) -> None:
    """These rows as a CSV file (UTF-8), as a spreadsheet saves labels.csv."""
    with open(path, "w", newline="", encoding="utf-8") as file:
        csv.writer(file).writerows(rows)


def file_digests(root: Path) -> dict[str, str]:
    """Every file under `root` (its path inside) with the SHA-256 of its bytes: equal only if no file changed."""
    return {str(path.relative_to(root)): hashlib.sha256(path.read_bytes()).hexdigest()
            for path in sorted(root.rglob("*")) if path.is_file()}
