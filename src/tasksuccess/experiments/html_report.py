"""The experiment's report: one self-contained report.html, the same tables as Markdown, every cell as CSV and JSON.

report.html needs no network and no other file: its figures are PNGs inlined as
data URIs (with, for each cell the figures show, the animated overlay preview
the cell drew, a WebP, where its record has one) and its style is inline. Each
figure marks itself once the browser has decoded it (`data-decoded="WIDTHxHEIGHT"`)
and shows a visible notice if it cannot be decoded, so a broken figure is seen,
not silently missing.
"""

from __future__ import annotations

import base64
import csv
import html
import json
from datetime import datetime, timezone
from pathlib import Path

from tasksuccess.evaluation.text_tables import write_json
from tasksuccess.experiments.figures import plot_over_time, plot_roc_pr, plot_sweep, shown_cells
from tasksuccess.experiments.plan import Plan
from tasksuccess.experiments.tables import Table, all_tables
from tasksuccess.core.safe_outputs import output_folder

REPORT_FOLDER = "report"
HTML_FILE = "report.html"
MARKDOWN_FILE = "tables.md"
CSV_FILE = "cells.csv"
JSON_FILE = "cells.json"
CSV_COLUMNS = ("name", "model", "task", "demos", "seed", "accuracy", "precision", "recall", "f1", "average_precision",
               "roc_auc", "tpr", "tnr", "voc", "final_progress_ranked_right", "return_ranked_right", "ece", "brier",
               "threshold", "threshold_rule", "decoder", "test_frames",
               "train_seconds", "train_seconds_per_image", "test_seconds_per_image", "cell_seconds", "finished_at",
               "model_folder")

STYLE = """
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; margin: 2em auto; max-width: 1280px;
       padding: 0 1em; color: #222; }
h1 { font-size: 1.6em; } h2 { font-size: 1.2em; margin-top: 2em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.86em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.55em; }
th { background: #f2f4f7; } td.number { text-align: right; font-variant-numeric: tabular-nums; }
p.note { color: #555; font-size: 0.9em; max-width: 70em; }
figure { margin: 1em 0; } img { max-width: 100%; border: 1px solid #eee; }
.broken { color: #b00; font-weight: bold; }
.scroll { overflow-x: auto; }
.previews { display: flex; flex-wrap: wrap; gap: 1em; } .previews figure { margin: 0; max-width: 340px; }
"""
IMAGE_TYPES = {".png": "image/png", ".webp": "image/webp"}


def write_report(out: Path, plan: Plan, records: list[dict]) -> Path:
    """Write <out>/report/ (report.html, tables.md, cells.csv, cells.json and the figures' PNGs), completely."""
    out = Path(out)
    tables = all_tables(plan, records)
    with output_folder(out / REPORT_FOLDER, "report", overwrite=True) as staging:
        figures = _figures(plan, out, records, staging)
        (staging / HTML_FILE).write_text(render_html(plan, tables, figures, len(plan.cells()), len(records),
                                                     _previews(plan, out, records)), encoding="utf-8")
        (staging / MARKDOWN_FILE).write_text(render_markdown(plan, tables), encoding="utf-8")
        write_json(records, staging / JSON_FILE)
        _write_csv(records, staging / CSV_FILE)
    return out / REPORT_FOLDER / HTML_FILE


def _figures(plan: Plan, out: Path, records: list[dict], folder: Path) -> dict[str, tuple[str, str, Path]]:
    """Figure id -> (title, caption, PNG path), for each figure there is data for."""
    if not records:
        return {}
    figures = {}
    if len(plan.demos) > 1:
        figures["sweep"] = ("", "Accuracy and F1 against the number of training demos, one line per model.",
                            plot_sweep(plan, records, folder / "sweep.png"))
    figures["over-time"] = ("P(success) over time", "P(success) over the first test demo of each task, every model on "
                            "the same axes; the dashed line is the labelled success.",
                            plot_over_time(plan, out, records, folder / "over_time.png"))
    figures["roc-pr"] = ("ROC and precision-recall curves", "ROC and precision-recall curves per model over every "
                         "test frame of every task; the areas in the legends.",
                         plot_roc_pr(plan, out, records, folder / "roc_pr.png"))
    return figures


def _previews(plan: Plan, out: Path, records: list[dict]) -> dict[str, tuple[str, Path]]:
    """Figure id -> (caption, WebP path): the overlay preview of each cell the figures show, where the cell drew one."""
    previews = {}
    for task in plan.data.tasks:
        for record in shown_cells(plan, records, task):
            path = out / "cells" / record["name"] / record.get("preview", "")
            if record.get("preview") and path.is_file():
                previews[f"preview-{record['name']}"] = (f"{record['cell']['model']} on {task}, test demo "
                                                        f"{record['data']['test'][0]}", path)
    return previews


def _html_table(table: Table) -> str:
    parts = [f'<div class="scroll"><table id="table-{table.id}">']
    if table.groups and any(label for label, _ in table.groups):
        parts.append("<tr>" + "".join(f'<th colspan="{span}">{html.escape(label)}</th>' for label, span in table.groups)
                     + "</tr>")
        # Under a group, the column's last word (e.g. "ACC" under "drawer-close"); ungrouped columns in full.
        labels, position = [], 0
        for group, span in table.groups:
            labels += [column.rsplit(" ", 1)[-1] if group else column for column in table.columns[position:position + span]]
            position += span
    else:
        labels = table.columns
    parts.append("<tr>" + "".join(f"<th>{html.escape(label)}</th>" for label in labels) + "</tr>")
    for row, texts in zip(table.rows, table.text_rows()):
        cells = []
        for value, text in zip(row, texts):
            numeric = not isinstance(value, str) or text == "n/a"
            cells.append(f'<td class="number">{html.escape(text)}</td>' if numeric else f"<td>{html.escape(text)}</td>")
        parts.append("<tr>" + "".join(cells) + "</tr>")
    parts.append("</table></div>")
    return "\n".join(parts)


def _figure_html(figure_id: str, caption: str, path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (f'<figure id="figure-{figure_id}"><img alt="{html.escape(caption)}" '
            f'src="data:{IMAGE_TYPES[path.suffix]};base64,{data}" '
            f"onload=\"this.dataset.decoded = this.naturalWidth + 'x' + this.naturalHeight\" "
            f"onerror=\"this.dataset.decoded = 'failed'; this.insertAdjacentHTML('afterend', "
            f"'<p class=broken>This figure could not be decoded.</p>')\">"
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


# The page, top to bottom: (table id, figure id); a figure without a table gets its own heading.
LAYOUT = (("accuracy", None), ("rates", None), ("progress", None), ("paper", None), ("sweep", "sweep"),
          (None, "over-time"), (None, "roc-pr"), ("timing", None), ("settings", None))


def render_html(plan: Plan, tables: list[Table], figures: dict[str, tuple[str, str, Path]], cells: int,
                finished: int, previews: dict[str, tuple[str, Path]] | None = None) -> str:
    title = plan.title or "tasksuccess experiment"
    made = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    status = (f"{finished} of {cells} cells finished" + ("" if finished == cells else
              " (the run is incomplete: rerun the same command to finish it)"))
    body = [f"<h1>{html.escape(title)}</h1>",
            f"<p>{html.escape(_summary(plan))}</p>",
            f'<p id="status">{html.escape(status)}; report written {made}.</p>']
    by_id = {table.id: table for table in tables}
    for table_id, figure_id in LAYOUT:
        if table_id in by_id:
            table = by_id[table_id]
            body.append(f"<h2>{html.escape(table.title)}</h2>")
            body.append(_html_table(table))
            if table.note:
                body.append(f'<p class="note">{html.escape(table.note)}</p>')
        if figure_id in figures:
            heading, caption, path = figures[figure_id]
            if heading:
                body.append(f"<h2>{html.escape(heading)}</h2>")
            body.append(_figure_html(figure_id, caption, path))
        if figure_id == "over-time" and previews:  # the same demos, as each model watched them
            body.append("<h2>The first test demo, as each model saw it</h2>")
            body.append('<p class="note">Each cell\'s overlay: P(success) over time, the threshold (yellow line), the '
                        'decision (badge) and the labelled success (blue); the video of any demo comes from '
                        '<code>tasksuccess evaluate MODEL DATA --overlay DIR</code>.</p>')
            shown = [_figure_html(preview_id, caption, path) for preview_id, (caption, path) in previews.items()]
            body.append('<div class="previews">' + "".join(shown) + "</div>")
    body.append("<h2>The plan</h2>")
    body.append(f"<pre>{html.escape(plan.text or json.dumps(plan.to_dict(), indent=1))}</pre>")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{STYLE}</style></head>\n<body>\n"
            + "\n".join(body) + "\n</body></html>\n")


def _summary(plan: Plan) -> str:
    data = plan.data
    if data.generated:
        source = {"sim": "Meta-World simulator demos", "synthetic": "synthetic demos"}[data.source]
        splits = (f"{source}; trained in the {data.train!r} look, tested on {data.test_demos} demos of the "
                  f"{data.unseen!r} look (with {data.target_demos} unlabelled target demos of it)")
    else:
        splits = (f"demos from {data.source}: trained on each task's train/ folder, tested on its test/ folder "
                  f"(with its target/ folder, labels unread, where there is one)")
    return (f"{len(plan.models)} model(s) x {len(data.tasks)} task(s) x {len(plan.demos)} demo count(s) "
            f"{list(plan.demos)} x {len(plan.seeds)} seed(s): {splits}; {plan.image_size}x{plan.image_size} frames, "
            f"at most {plan.epochs} epochs, {plan.threads} thread(s) per cell. Metrics pool every test frame of a "
            f"task; thresholds come from training data and the unlabelled target frames, never from test labels.")


def render_markdown(plan: Plan, tables: list[Table]) -> str:
    lines = [f"<!-- written by `tasksuccess experiment report`; {_summary(plan)} -->", ""]
    for table in tables:
        if table.id == "settings":
            continue  # one row per cell: in cells.csv
        lines += [f"**{table.title}**", "", "| " + " | ".join(table.columns) + " |",
                  "|" + "|".join("---" for _ in table.columns) + "|"]
        lines += ["| " + " | ".join(row) + " |" for row in table.text_rows()]
        if table.note:
            lines += ["", table.note]
        lines.append("")
    return "\n".join(lines)


def _write_csv(records: list[dict], path: Path) -> None:
    with open(path, "w", newline="", encoding="utf-8") as file:
        writer = csv.writer(file)
        writer.writerow(CSV_COLUMNS)
        for record in records:
            row = {**record["cell"], **record["metrics"], **record["calibration"], **record["timing"],
                   "name": record["name"], "threshold": record["threshold"]["value"],
                   "threshold_rule": record["threshold"]["rule"], "decoder": record["threshold"]["decoder"],
                   "test_frames": record["test_frames"], "finished_at": record["finished_at"],
                   "model_folder": f"cells/{record['name']}/{record['model_folder']}"}
            writer.writerow(["" if row.get(column) is None else row[column] for column in CSV_COLUMNS])

