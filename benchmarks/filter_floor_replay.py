"""A temporal filter whose success may end, replayed on the reliability benchmark's stored runs.

Expert demos never lose their success, so the filter's success -> failure rate is
the floor (0.001 per frame). The behaviour benchmark asks whether a higher floor
(an agent may undo the task) helps; this replays the default decision policy
(temperature+prior, blend, filter) on the stored logits of `make demo`'s t-fcn
(reliability-results/results-demo/new/t-fcn, both splits) with the rate floored at
each value, so the cost on expert demos is known without training anything.

    .venv/bin/python benchmarks/filter_floor_replay.py
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from reliability import score
from reliability_data import split_of

from tasksuccess.evaluation.text_tables import format_table

RUNS = Path(__file__).parent / "reliability-results" / "results-demo" / "new" / "t-fcn"
FLOORS = (None, 0.01, 0.02, 0.05, 0.1)


def main() -> None:
    rows = []
    for floor in FLOORS:
        accuracy = {"chosen-on": [], "held-out": []}
        for path in sorted(RUNS.glob("*.json")):
            record = json.loads(path.read_text())
            record = record.get("adabn", record)
            if floor is not None:
                record["filter"]["to_failure"] = max(record["filter"]["to_failure"], floor)
            accuracy[split_of(path.stem.split("-seed")[0])].append(
                score(record, "temperature+prior", "blend", "filter")["accuracy"])
        rows.append(["learned (0.001)" if floor is None else floor,
                     *(f"{np.mean(values):.4f} (worst {np.min(values):.3f}, {len(values)} cells)"
                       for values in accuracy.values())])
    print(format_table(rows, ["success -> failure rate at least", "chosen-on mean accuracy", "held-out mean accuracy"]))


if __name__ == "__main__":
    main()
