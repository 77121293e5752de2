"""Random and damaged inputs to relabel: a clean copy or one TaskSuccessError line, and the source never changed.

One small LeRobot v3.0 dataset (our writer's: one camera, two episodes, every
statistic LeRobot keeps) and one tiny model are made once. Each example changes
one file of a copy of the dataset (meta/info.json, meta/stats.json, the episodes
or data parquet: random bytes, flipped bytes, one JSON value, one column) and
draws relabel's options (reward, success_reward, camera, workers) among good and
odd values. A run that succeeds must give a copy our reader reads back with the
new columns; a run that fails must say so in one line and leave no copy.
"""

from __future__ import annotations

import io
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from helpers.demos import square_demo
from helpers.files import file_digests
from helpers.fuzz import mutated
from hypothesis import event, given, settings
from hypothesis import strategies as st

from tasksuccess.demos import read_demos, write_demos
from tasksuccess.core.errors import TaskSuccessError
from tasksuccess.reward import relabel_lerobot
from tasksuccess.training import fit

INFO, STATS = "meta/info.json", "meta/stats.json"
DATA = "data/chunk-000/file-000.parquet"
EPISODES = "meta/episodes/chunk-000/file-000.parquet"
LENGTHS = (5, 4)


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("lerobot") / "dataset"
    write_demos([square_demo(index, frames=length, size=64) for index, length in enumerate(LENGTHS)], root,
                format="lerobot")
    return root


@pytest.fixture(scope="module")
def model(tmp_path_factory, base) -> Path:
    folder = tmp_path_factory.mktemp("model") / "fcn"
    fit("fcn", read_demos(base), image_size=64, width=4, epochs=1, folds=2, precision="fp32",
        progress=False).save(folder)
    return folder


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**20), 10**20) | st.floats() | st.text(max_size=8)
    | st.sampled_from(["v3.0", "v2.1", "bool", "float32", "video", "../x", "/etc/hostname"]),
    lambda children: st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=5), children, max_size=3),
    max_leaves=5,
)
ELEMENTS = (st.integers(-(2**63), 2**63 - 1), st.integers(-2, 9), st.floats(), st.text(max_size=4), st.booleans(),
            st.lists(st.floats(), max_size=2), st.lists(st.booleans(), max_size=2))


@st.composite
def parquet_edit(draw, path: Path):
    """The parquet file with one column's values replaced (one type, some missing), or the column dropped; None
    where pyarrow cannot hold the values drawn."""
    columns = pq.read_table(path).to_pydict()
    rows = len(next(iter(columns.values())))
    key = draw(st.sampled_from(sorted(columns)))
    if draw(st.integers(0, 3)) == 0:
        del columns[key]
    else:
        element = draw(st.sampled_from(ELEMENTS))
        columns[key] = draw(st.lists(element | st.none(), min_size=rows, max_size=rows))
    try:
        buffer = io.BytesIO()
        pq.write_table(pa.table(columns), buffer)
    except (pa.ArrowException, ValueError, TypeError, OverflowError):
        return None
    return buffer.getvalue()


@st.composite
def json_edit(draw, original: dict):
    """A JSON file with one value (top level, or one level down) replaced or removed, or the whole file replaced."""
    value = json.loads(json.dumps(original))
    if draw(st.integers(0, 5)) == 0:
        return json.dumps(draw(JSON_VALUES)).encode()
    owner = value
    key = draw(st.sampled_from(sorted(owner)))
    if isinstance(owner[key], dict) and owner[key] and draw(st.booleans()):
        owner, key = owner[key], draw(st.sampled_from(sorted(owner[key])))
    if draw(st.integers(0, 4)) == 0:
        owner.pop(key)
    else:
        owner[key] = draw(JSON_VALUES)
    return json.dumps(value).encode()


@st.composite
def dataset_change(draw, base: Path) -> tuple[str, bytes]:
    target = draw(st.sampled_from((INFO, STATS, STATS, EPISODES, EPISODES, DATA)))
    original = (base / target).read_bytes()
    kinds = [st.binary(max_size=128), mutated(original, fewest=1, most=6)]
    if target.endswith(".json"):
        kinds += [json_edit(json.loads(original))] * 3  # JSON values most often: they reach the checks
    else:
        kinds += [parquet_edit(base / target)] * 3
    content = draw(st.one_of(kinds))
    return target, original if content is None else content


GOOD_OPTIONS = {"reward": st.sampled_from(["binary", "probability", "log-probability"]),
                "success_reward": st.sampled_from([1.0, -2.5, 0, 10**6]) | st.floats(-1e6, 1e6),
                "camera": st.sampled_from([None, "all", "observation.images.main"]), "workers": st.just(1)}
ODD_OPTIONS = {"reward": st.sampled_from(["Binary", "", "log"]),
               "success_reward": st.sampled_from([float("nan"), float("inf"), -float("inf"), "1", None, True]),
               "camera": st.sampled_from(["observation.images.side", "", ",", "all,all"]),
               "workers": st.sampled_from([0, -1, True, "2", 1.5])}


@st.composite
def relabel_options(draw) -> dict:
    """Good values for every option, or for all but one (a third of the time), which gets an odd one."""
    options = {name: draw(values) for name, values in GOOD_OPTIONS.items()}
    if draw(st.integers(0, 2)) == 0:
        odd = draw(st.sampled_from(sorted(ODD_OPTIONS)))
        options[odd] = draw(ODD_OPTIONS[odd])
    return options


def no_copy_beside(out: Path) -> bool:
    """No copy and no staging folder; a work folder only where it holds scores a rerun resumes from."""
    work = out.parent / f".{out.name}.relabel-work"
    return not out.exists() and not list(out.parent.glob(f".{out.name}.partial-*")) and \
        (not work.exists() or bool(list(work.glob("episode_*.npz"))))


@settings(max_examples=80, derandomize=True, deadline=None, database=None)
@given(data=st.data())
def test_relabel_survives_damaged_metadata_and_odd_options(base, model, data):
    target, content = data.draw(dataset_change(base))
    options = data.draw(relabel_options())
    with tempfile.TemporaryDirectory() as folder:
        root, out = Path(folder) / "dataset", Path(folder) / "copy"
        shutil.copytree(base, root)
        (root / target).write_bytes(content)
        before = file_digests(root)
        try:
            done = relabel_lerobot(model, root, out, progress=False, log=lambda line: None, **options)
        except TaskSuccessError as error:
            event(type(error).__name__)
            assert "\n" not in str(error), str(error)
            assert no_copy_beside(out)
            done = None
        assert file_digests(root) == before  # the source is only read
        if done is not None:
            event("a copy")
            demos = read_demos(out, labels="next.success")
            assert len(demos) == done.episodes and sum(len(demo) for demo in demos) == done.frames
            table = pq.read_table(out / DATA)
            assert np.isfinite(table["next.reward"].to_numpy()).all()
            assert json.loads((out / INFO).read_text())["features"]["next.success"]["dtype"] == "bool"
