"""The experiment report in a real browser (headless Chromium), and its CSV, JSON and Markdown."""

from __future__ import annotations

import base64
import csv
import io
import json
import re
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest
from helpers.browser import chromium_path
from PIL import Image

from tasksuccess.cli import main
from tasksuccess.experiments import load_plan


def browser(*arguments: str) -> str:
    result = subprocess.run([chromium_path(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                             "--virtual-time-budget=10000", *arguments], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout


class Page(HTMLParser):
    """The tables (id -> rows of cell texts) and images (their attributes) of a page, as the browser left it."""

    def __init__(self, html: str) -> None:
        super().__init__()
        self.tables: dict[str, list[list[str]]] = {}
        self.images: list[dict] = []
        self._table = self._row = self._cell = None
        self.feed(html)

    def handle_starttag(self, tag, attributes):
        attributes = dict(attributes)
        if tag == "table":
            self._table = self.tables.setdefault(attributes.get("id", ""), [])
        elif tag == "tr" and self._table is not None:
            self._row = []
            self._table.append(self._row)
        elif tag in ("td", "th") and self._row is not None:
            self._cell = []
        elif tag == "img":
            self.images.append(attributes)

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


@pytest.mark.slow
@pytest.mark.browser
def test_the_report_in_a_browser_holds_the_cells_numbers_and_decoded_figures(tiny_experiment, tmp_path):
    report = tiny_experiment.out / "report"
    page = Page(browser("--dump-dom", (report / "report.html").as_uri()))
    cells = {record["name"]: record for record in json.loads((report / "cells.json").read_text())}
    assert len(cells) == 4

    def cell(model, demos):
        return cells[f"push-block__{model}__demos-{demos}__seed-0"]["metrics"]

    # The paper's table (3 demos, the largest here): per task ACC, F1, AP, then the mean over the one task.
    rows = {row[0]: row[1:] for row in page.tables["table-accuracy"][2:]}
    assert set(rows) == {"fcn", "t-fcn"}
    for model, values in rows.items():
        metrics = cell(model, 3)
        expected = [f"{metrics[key]:.3f}" for key in ("accuracy", "f1", "average_precision")]
        assert values == expected + expected
    rates = {row[0]: row[1:] for row in page.tables["table-rates"][2:]}
    assert rates["fcn"][:2] == [f"{cell('fcn', 3)[key]:.3f}" for key in ("tpr", "tnr")]
    sweep = {row[0]: row[1:] for row in page.tables["table-sweep"][2:]}
    for model in ("fcn", "t-fcn"):
        assert sweep[model] == [f"{cell(model, demos)[key]:.3f}" for demos in (2, 3) for key in ("accuracy", "f1")]
    settings = page.tables["table-settings"][1:]
    assert len(settings) == 4
    for row in settings:
        assert row[7] == f"{cells[row[0]]['threshold']['value']:.3f}"

    # Every figure is there, the browser decoded it, and it is the PNG the report inlined.
    assert len(page.images) == 5  # three figures and the overlay previews of the two cells they show
    for image in page.images:
        decoded = image.get("data-decoded", "")
        assert re.fullmatch(r"[1-9]\d*x[1-9]\d*", decoded), f"{image.get('alt')}: not decoded ({decoded!r})"
        data = base64.b64decode(image["src"].split(",", 1)[1])
        width, height = Image.open(io.BytesIO(data)).size
        assert decoded == f"{width}x{height}"

    shot = tmp_path / "report.png"
    browser(f"--screenshot={shot}", "--window-size=1280,1600", (report / "report.html").as_uri())
    pixels = np.asarray(Image.open(shot).convert("RGB"))
    assert pixels.shape == (1600, 1280, 3) and pixels.std() > 20  # a rendered page, not a blank one


def test_the_report_writes_csv_json_and_markdown_with_the_same_numbers(tiny_experiment):
    report = tiny_experiment.out / "report"
    cells = {record["name"]: record for record in json.loads((report / "cells.json").read_text())}
    with open(report / "cells.csv", newline="") as file:
        rows = list(csv.DictReader(file))
    assert {row["name"] for row in rows} == set(cells)
    for row in rows:
        assert float(row["accuracy"]) == pytest.approx(cells[row["name"]]["metrics"]["accuracy"])
        assert (tiny_experiment.out / row["model_folder"] / "model.json").is_file()
    markdown = (report / "tables.md").read_text()
    fcn = cells["push-block__fcn__demos-3__seed-0"]["metrics"]
    assert f"| fcn | {fcn['accuracy']:.3f} | {fcn['f1']:.3f} | {fcn['average_precision']:.3f} |" in markdown


def test_the_report_measures_the_progress_of_the_models_with_a_timing_path(tiny_experiment):
    report = tiny_experiment.out / "report"
    cells = {record["name"]: record["metrics"] for record in json.loads((report / "cells.json").read_text())}
    timed, plain = cells["push-block__t-fcn__demos-3__seed-0"], cells["push-block__fcn__demos-3__seed-0"]
    assert plain["voc"] is None and -1.0 <= timed["voc"] <= 1.0
    markdown = (report / "tables.md").read_text()
    assert "**The progress as a dense reward per model and task (3 training demos" in markdown
    assert "| fcn | n/a | n/a | n/a | n/a | n/a | n/a |" in markdown
    assert f"| t-fcn | {timed['voc']:.3f} |" in markdown
    with open(report / "cells.csv", newline="") as file:
        voc = {row["name"]: row["voc"] for row in csv.DictReader(file)}
    assert voc["push-block__fcn__demos-3__seed-0"] == "" and float(voc["push-block__t-fcn__demos-3__seed-0"]) == \
        pytest.approx(timed["voc"])


def test_the_cli_rewrites_the_report_and_prints_the_tables(tiny_experiment, capsys):
    report = tiny_experiment.out / "report" / "report.html"
    report.unlink()
    assert main(["experiment", "report", str(tiny_experiment.out)]) == 0
    output = capsys.readouterr().out
    assert "ACC, F1 and AP (PR-AUC) per model and task" in output and "report of 4 finished cell(s)" in output
    assert report.is_file() and "4 of 4 cells finished" in report.read_text()


def test_the_cli_prints_presets_and_estimates_without_running(tmp_path, capsys):
    assert main(["experiment", "preset", "quick"]) == 0
    preset = capsys.readouterr().out
    (tmp_path / "quick.toml").write_text(preset)
    assert load_plan(tmp_path / "quick.toml").cells() == load_plan("quick").cells()
    assert main(["experiment", "run", "paper", "--estimate"]) == 0
    output = capsys.readouterr().out
    assert re.search(r"paper: \d+ cells \(8 models x 6 tasks x 5 demo counts x 3 seeds\); estimated [\d.]+ (h|days)",
                     output), output
