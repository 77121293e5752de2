"""A copy of a LeRobotDataset with some per-frame columns set, every other byte as it was.

The copy keeps the source's layout (v3.0 or v2.1): every file is copied as it is
(videos, tasks, images, READMEs), except the data parquet files, rewritten with
the new columns (row order, the other columns and their schema kept), and the
metadata that describes those columns: `meta/info.json`'s features,
`meta/stats.json`, and the per-episode statistics (v3.0: the `stats/<column>/<stat>`
columns of `meta/episodes/`; v2.1: `meta/episodes_stats.jsonl`) where the source
has them, with the statistics it already keeps (min, max, mean, std, count, and
quantiles such as q01 when it has those).

Statistics are computed as LeRobot computes them (lerobot_writer.py): min and
max in the column's own type (a bool column's stay bool), quantiles from LeRobot's
histogram, and meta/stats.json aggregated from the episodes' statistics; a
statistics column the source has keeps its parquet type.

The copy is meant to be published, so it holds only what lies in the dataset:
a link is followed only to a file inside the dataset or inside a Hugging Face
cache's `blobs/` (a snapshot there is made of links into ../../blobs/); any other
link (outside, to a folder, broken or a loop) is refused before anything is
written, rather than copied as a link, which would dangle or point elsewhere in
the published copy. Copied files and folders get the modes the user's umask gives
a fresh write (an executable stays executable), not the source's.

The layout is read by the reader's own checked lookup (every episode's
metadata, every file it names inside the folder), so it trusts what it reads.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tasksuccess.demos.lerobot_writer import QUANTILE, aggregate_statistics, feature_statistics
from tasksuccess.core.errors import DataError
from tasksuccess.core.safe_outputs import MANIFEST, new_file_mode

INFO = Path("meta") / "info.json"
STATS = Path("meta") / "stats.json"
EPISODE_STATS_V21 = Path("meta") / "episodes_stats.jsonl"
STAT_PREFIX = "stats/"


@dataclass(frozen=True)
class Column:
    """A per-frame column to write: its name and LeRobot feature dtype ("float32" or "bool")."""

    name: str
    dtype: str

    def arrow_type(self):
        import pyarrow as pa

        return {"float32": pa.float32(), "bool": pa.bool_()}[self.dtype]

    def empty(self, rows: int) -> np.ndarray:
        return np.zeros(rows, dtype=np.float32 if self.dtype == "float32" else bool)


@dataclass(frozen=True)
class Episode:
    """Where one episode's rows and videos are, relative to the dataset's folder."""

    index: int
    data: str
    videos: dict[str, str]  # video feature -> its file


@dataclass(frozen=True)
class Layout:
    """A dataset as its metadata lays it out: info.json, each episode's files, the files of episode metadata."""

    root: Path
    info: dict
    episodes: list[Episode]  # in index order
    episode_files: list[str]  # v3.0: the meta/episodes parquet files; v2.1: none
    folders: list[str]  # every folder in the dataset, each after the one holding it
    files: list[str]  # every file in the dataset (a link: one checked to lead to a file it may copy)
    stats: dict | None  # meta/stats.json, when the dataset has one
    episode_stats: list[dict] | None  # v2.1: the lines of meta/episodes_stats.jsonl, when the dataset has it

    @property
    def data_files(self) -> list[str]:
        return sorted({episode.data for episode in self.episodes})

    def cameras(self, camera: str) -> list[str]:
        """The camera features a reader option names ("all", or comma-separated keys)."""
        every = [key for key, feature in self.info["features"].items() if feature["dtype"] in ("video", "image")]
        return every if camera == "all" else [name.strip() for name in camera.split(",") if name.strip()]


def read_layout(root: Path) -> Layout:
    """Each episode's data file and video files, as the reader finds them, and the files of episode metadata."""
    from tasksuccess.demos.lerobot import episode_files

    folders, files = dataset_tree(root)
    info, found = episode_files(root)
    episodes = [Episode(index, str(data.relative_to(root)), {key: str(path.relative_to(root))
                                                             for key, path in videos.items()})
                for index, data, videos in found]
    metadata = sorted(path.relative_to(root) for path in (root / "meta" / "episodes").glob("*/*.parquet"))
    episode_metadata = [] if info["codebase_version"] == "v2.1" else [str(path) for path in metadata]
    stats = _json_object(_text(root / STATS), root / STATS) if (root / STATS).is_file() else None
    return Layout(root, info, episodes, episode_metadata, folders, files, stats, _episode_stats_lines(root))


def _text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, ValueError) as error:
        raise DataError(f"{path}: cannot be read ({error})") from None


def _json_object(text: str, where: Path | str) -> dict:
    """The JSON object in `text`; a DataError naming `where` when it is none."""
    try:
        value = json.loads(text)
    except ValueError as error:
        raise DataError(f"{where}: not readable as JSON ({error}); relabel rewrites its statistics") from None
    if not isinstance(value, dict):
        raise DataError(f"{where}: holds {type(value).__name__} where a JSON object of statistics belongs")
    return value


def _episode_stats_lines(root: Path) -> list[dict] | None:
    """v2.1's meta/episodes_stats.jsonl, each line checked: an object with an episode_index and its stats object."""
    path = root / EPISODE_STATS_V21
    if not path.is_file():
        return None
    lines = []
    for number, line in enumerate(_text(path).splitlines(), start=1):
        if not line.strip():
            continue
        entry = _json_object(line, f"{path} line {number}")
        index, stats = entry.get("episode_index"), entry.get("stats", {})
        if isinstance(index, bool) or not isinstance(index, int) or not isinstance(stats, dict):
            raise DataError(f"{path} line {number}: needs a whole-number episode_index and a stats object")
        lines.append(entry)
    return lines


def dataset_tree(root: Path) -> tuple[list[str], list[str]]:
    """The dataset's folders and files, relative to it; a DataError naming the first link it may not follow."""
    allowed = [root.resolve(), *_hub_blobs(root.resolve())]
    folders, files = [], []
    for folder, folder_names, file_names in os.walk(root):  # a link to a folder is listed here, not walked into
        here = Path(folder)
        folder_names.sort()
        for name in [*folder_names, *sorted(file_names)]:
            if (here / name).is_symlink():
                _check_link(here / name, allowed)
            elif name in file_names and not (here / name).is_file():  # a FIFO would block the copy, a device be read
                raise DataError(f"{here / name}: is not a regular file; relabel copies files only (nothing was "
                                "written)")
        folders += [str((here / name).relative_to(root)) for name in folder_names]
        files += [str((here / name).relative_to(root)) for name in sorted(file_names)]
    return folders, files


def _hub_blobs(root: Path) -> list[Path]:
    """The `blobs/` folder of the Hugging Face cache repository `root` is a snapshot of (or lies in), if any."""
    return [folder.parent / "blobs" for folder in root.parents if folder.name == "snapshots"][:1]


def _check_link(link: Path, allowed: list[Path]) -> None:
    target = os.readlink(link)
    try:
        resolved = link.resolve(strict=True)
    except (OSError, RuntimeError):  # missing, or a loop
        raise DataError(f"{link}: is a link to {target}, which leads to no file (missing, or a loop of links); "
                        "relabel copies what links point to: replace or remove it (nothing was written)") from None
    if not resolved.is_file():
        raise DataError(f"{link}: is a link to {target}, not to a file; relabel follows links to files only, in the "
                        "dataset or a Hugging Face cache's blobs/: replace or remove it (nothing was written)")
    if not any(resolved.is_relative_to(folder) for folder in allowed):
        raise DataError(f"{link}: is a link to {target}, outside the dataset; relabel would copy that file into a "
                        "copy meant to be published, so it follows links only inside the dataset or a Hugging Face "
                        "cache's blobs/: replace or remove it (nothing was written)")


def _copy_files(layout: Layout, staging: Path, skipped: set[Path]) -> None:
    """Every file but the `skipped`, by contents (through its checked link), with the mode a fresh write gets."""
    for name in layout.folders:
        (staging / name).mkdir(exist_ok=True)
    for name in layout.files:
        if Path(name) in skipped:
            continue
        shutil.copyfile(layout.root / name, staging / name)
        if os.stat(layout.root / name).st_mode & 0o111:
            os.chmod(staging / name, new_file_mode(executable=True))


def write_copy(layout: Layout, staging: Path, columns: list[Column], values: Callable[[int], dict[str, np.ndarray]],
               removed: list[str]) -> None:
    """Copy the dataset into `staging` with `columns` set from `values(episode index)` (one array per column, in
    frame_index order) and the `removed` columns dropped, data and metadata alike."""
    root = layout.root
    rewritten = {INFO, STATS, EPISODE_STATS_V21, *map(Path, layout.data_files), *map(Path, layout.episode_files)}
    _copy_files(layout, staging, rewritten | {Path(MANIFEST)})
    listed = {episode.index for episode in layout.episodes}
    per_episode: dict[int, dict[str, np.ndarray]] = {}
    for name in layout.data_files:
        per_episode.update(_rewrite_data_file(root / name, staging / name, columns, values, listed, removed))
    _write_info(layout.info, staging / INFO, columns, removed)
    if layout.stats is not None:
        stats = layout.stats
        kept = {key for entry in stats.values() if isinstance(entry, dict) for key in entry}
        stats = {name: entry for name, entry in stats.items() if name not in removed}
        stats.update({column.name: aggregate_statistics([statistics(per_episode[index][column.name], kept)
                                                         for index in sorted(per_episode)]) for column in columns})
        _write_json(staging / STATS, stats)
    for name in layout.episode_files:
        _rewrite_episodes_file(root / name, staging / name, per_episode, removed)
    if layout.episode_stats is not None:
        _write_episode_stats_lines(layout.episode_stats, staging / EPISODE_STATS_V21, per_episode, removed)


def statistics(values: np.ndarray, kept: set[str]) -> dict[str, list]:
    """LeRobot's statistics of a one-number column: min, max, mean, std and count, and the quantiles among `kept` (the
    statistics the dataset keeps for its other features)."""
    return feature_statistics(values, sorted(name for name in kept if QUANTILE.fullmatch(name)))


def _rewrite_data_file(source: Path, target: Path, columns: list[Column], values, listed: set[int],
                       removed: list[str]) -> dict[int, dict[str, np.ndarray]]:
    """Write `source` to `target` with the columns set, each row from its episode's values at its frame_index rank."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(source)
    episode = table.column("episode_index").to_numpy()
    frame = table.column("frame_index").to_numpy()
    order = np.lexsort((frame, episode))  # the rows by episode, then by frame_index, as the reader orders frames
    starts = np.flatnonzero(np.r_[True, episode[order][1:] != episode[order][:-1]]) if len(order) else np.array([], int)
    filled = {column.name: column.empty(len(table)) for column in columns}
    found = {}
    for start, end in zip(starts, [*starts[1:], len(order)]):
        rows, index = order[start:end], int(episode[order[start]])
        if index not in listed:
            raise DataError(f"{source}: holds rows of episode {index}, which the episode metadata does not list")
        found[index] = values(index)
        for name, array in found[index].items():
            if len(array) != len(rows):
                raise DataError(f"{source}: holds {len(rows)} rows of episode {index}, which was scored on "
                                f"{len(array)} frames")
            filled[name][rows] = array
    table = table.drop_columns([name for name in removed if name in table.column_names])
    for column in columns:
        field = pa.field(column.name, column.arrow_type())
        array = pa.array(filled[column.name], field.type)
        if column.name in table.column_names:
            table = table.set_column(table.column_names.index(column.name), field, array)
        else:
            table = table.append_column(field, array)
    table = table.replace_schema_metadata(_huggingface_metadata(table.schema.metadata, columns, removed))
    target.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, target)
    return found


def _huggingface_metadata(metadata: dict | None, columns: list[Column], removed: list[str]) -> dict | None:
    """The schema metadata, with the Hugging Face `datasets` features (when the file has them) saying the new types."""
    if not metadata or b"huggingface" not in metadata:
        return metadata
    try:
        described = json.loads(metadata[b"huggingface"])
        features = described["info"]["features"]
    except (ValueError, KeyError, TypeError):
        return metadata
    for name in removed:
        features.pop(name, None)
    for column in columns:
        features[column.name] = {"dtype": column.dtype, "_type": "Value"}
    return {**metadata, b"huggingface": json.dumps(described).encode()}


def _write_info(info: dict, target: Path, columns: list[Column], removed: list[str]) -> None:
    features = {name: feature for name, feature in info["features"].items() if name not in removed}
    for column in columns:
        features[column.name] = {"dtype": column.dtype, "shape": [1], "names": None}
    _write_json(target, {**info, "features": features})


def _stat_column(name: str) -> tuple[str, str] | None:
    """(feature, statistic) of a per-episode statistics column `stats/<feature>/<stat>`; None for other columns."""
    if not name.startswith(STAT_PREFIX) or "/" not in name[len(STAT_PREFIX):]:
        return None
    feature, stat = name[len(STAT_PREFIX):].rsplit("/", 1)
    return feature, stat


def _rewrite_episodes_file(source: Path, target: Path, per_episode: dict, removed: list[str]) -> None:
    """A v3.0 meta/episodes parquet file: its statistics columns of the written columns recomputed, when it has any."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(source)
    existing = {name: found for name in table.column_names if (found := _stat_column(name))}
    if not existing:
        shutil.copyfile(source, target)
        return
    kept = {stat for _, stat in existing.values()}
    table = table.drop_columns([name for name, (feature, _) in existing.items() if feature in removed])
    rows = [per_episode[int(index)] for index in table.column("episode_index").to_pylist()]
    for feature in rows[0] if rows else []:
        computed = [statistics(row[feature], kept) for row in rows]
        for stat in sorted(computed[0]):
            name = f"{STAT_PREFIX}{feature}/{stat}"
            array = pa.array([entry[stat] for entry in computed])  # LeRobot's types: a bool column's min is bool
            if name in table.column_names:  # the source's type kept
                field = table.schema.field(name)
                try:
                    array = array.cast(field.type)
                except pa.ArrowException:
                    raise DataError(f"{source}: column {name} is of type {field.type}, which cannot hold its "
                                    f"statistics ({array.type}, as LeRobot writes them)") from None
                table = table.set_column(table.column_names.index(name), field, array)
            else:
                table = table.append_column(name, array)
    target.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, target)


def _write_episode_stats_lines(entries: list[dict], target: Path, per_episode: dict, removed: list[str]) -> None:
    """v2.1's meta/episodes_stats.jsonl: each episode's line with the written columns' statistics recomputed."""
    lines = []
    for entry in entries:
        stats = {name: value for name, value in entry.get("stats", {}).items() if name not in removed}
        kept = {key for value in stats.values() if isinstance(value, dict) for key in value}
        for feature, values in per_episode.get(entry["episode_index"], {}).items():
            stats[feature] = statistics(values, kept)
        lines.append(json.dumps({**entry, "stats": stats}))
    target.write_text("".join(line + "\n" for line in lines), encoding="utf-8")


def _write_json(path: Path, value: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(value, indent=4) + "\n", encoding="utf-8")
