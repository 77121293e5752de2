"""A screenshot of an experiment's report.html in headless Chromium, for the README.

    python benchmarks/report_screenshot.py runs/quick/report/report.html benchmarks/quick-report.png

Needs Debian's chromium (make test installs it). The page is rendered 1280 px
wide, tall enough for the first tables and figures.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--height", type=int, default=2200)
    args = parser.parse_args()
    browser = shutil.which("chromium") or shutil.which("chromium-headless-shell")
    if browser is None:
        print("no chromium: apt-get install chromium", file=sys.stderr)
        return 1
    subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                    "--virtual-time-budget=10000", f"--window-size=1280,{args.height}", f"--screenshot={args.out}",
                    args.report.resolve().as_uri()], check=True, capture_output=True)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
