"""What a classifier's training was: the typed record that model.json keeps under "training".

What drives behaviour after training is a named attribute, read as one: the training data
(`data.success_fraction` for adaptation, `data.reading` and `data.cameras` wherever new data is
read, `data.names`), the out-of-fold predictions that thresholds are chosen on (`out_of_fold`),
whether bf16 keeps fp32's decisions (`bf16_decision_agreement`), the training options (`config`),
the pretrained backbone (`backbone`), the time it took (`seconds`, `image_passes`,
`time_per_image`), the thresholds chosen (`threshold`, `thresholds`), and what adaptation wrote
(`decoder_choice`, `target_agreement`, `target_data`, `calibration`, `batch_norm_statistics`).
Keys that nothing reads (the history, the memory estimate, the class counts ...) stay in `extra`.

A record writes back exactly the JSON the dict it replaces held: the same keys, nested the same
way, in the order they were first given a value (a record read from model.json keeps the file's
order; a field given a value later comes after, as a new key of a dict did). A saved model's
model.json is thus what earlier versions wrote, and every shape an earlier version saved reads
back: a missing key is a field left unset (None; an empty `data` summary, an empty `config`), and
a value a named field cannot hold (an older file's) stays in `extra` under its own key, written
back as it was read.

Code written against the dict goes on working: `record["key"]`, `record.get("key")`,
`"key" in record`, `record["key"] = value` and `record.update(...)` read and write model.json's
view of that key (a nested record is read as a new dict, so change it through its attributes).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from functools import cache
from typing import Any, ClassVar

_UNREADABLE = object()  # a JSON value that a named field cannot hold: kept in `extra`


class KeyedRecord:
    """A dataclass that stands for one JSON object: named fields, `extra` for its other keys, the keys' order kept.

    `NESTED` names the fields whose JSON object is itself a record (field -> its type), `NESTED_BY_NAME` those whose
    JSON object maps names to records (the thresholds of each decoder)."""

    NESTED: ClassVar[dict[str, type[KeyedRecord]]] = {}
    NESTED_BY_NAME: ClassVar[dict[str, type[KeyedRecord]]] = {}
    extra: dict[str, Any]

    @classmethod
    def named(cls) -> tuple[str, ...]:
        """The keys that are fields of their own."""
        return _named(cls)

    def __post_init__(self) -> None:
        # a record made in code writes the fields given a value, in the order they are declared, then `extra`'s keys
        keys = [name for name in self.named() if not _unset(getattr(self, name))]
        object.__setattr__(self, "_keys", keys + [key for key in self.extra if key not in keys])

    def __setattr__(self, name: str, value) -> None:
        object.__setattr__(self, name, value)
        keys = self.__dict__.get("_keys")
        if keys is not None and name in self.named():  # after __init__: a field given a value is written
            self.extra.pop(name, None)
            if name not in keys:
                keys.append(name)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]):
        """The record of a JSON object of any shape this package wrote (missing keys, unknown keys, older values)."""
        if not isinstance(data, Mapping):
            raise TypeError(f"a {cls.__name__} is read from a JSON object, not a {type(data).__name__}")
        given, extra = {}, {}
        for key, value in data.items():
            parsed = cls.read_field(key, value) if key in cls.named() else _UNREADABLE
            if parsed is _UNREADABLE:
                extra[key] = value
            else:
                given[key] = parsed
        record = cls(**given, extra=extra)
        object.__setattr__(record, "_keys", list(data))
        return record

    @classmethod
    def read_field(cls, name: str, value):
        """Field `name`'s value from its JSON (`_UNREADABLE` if the field cannot hold it)."""
        if value is None:
            return None if _default(cls, name) is None else _UNREADABLE
        if name in cls.NESTED:
            return cls.NESTED[name].from_dict(value) if isinstance(value, Mapping) else _UNREADABLE
        if name in cls.NESTED_BY_NAME:
            if not isinstance(value, Mapping) or not all(isinstance(item, Mapping) for item in value.values()):
                return _UNREADABLE
            return {key: cls.NESTED_BY_NAME[name].from_dict(item) for key, item in value.items()}
        return value

    def keys(self) -> list[str]:
        """The record's keys in model.json, in the order they are written."""
        named = self.named()
        keys = [key for key in self._keys if key in self.extra or key in named]
        keys += [name for name in named if name not in keys and not _unset(getattr(self, name))]
        return keys + [key for key in self.extra if key not in keys]

    def to_dict(self) -> dict[str, Any]:
        """The JSON object model.json holds (numpy values are left for the writer to convert)."""
        return {key: self.extra[key] if key in self.extra else _as_json(getattr(self, key)) for key in self.keys()}

    # ---- the dict's ways, for code written against it ----
    def __getitem__(self, key: str):
        if key not in self.keys():
            raise KeyError(key)
        return self.extra[key] if key in self.extra else _as_json(getattr(self, key))

    def __contains__(self, key: object) -> bool:
        return key in self.keys()

    def __iter__(self):
        return iter(self.keys())

    def get(self, key: str, default=None):
        return self[key] if key in self else default

    def __setitem__(self, key: str, value) -> None:
        parsed = self.read_field(key, value) if key in self.named() else _UNREADABLE
        if parsed is not _UNREADABLE:
            setattr(self, key, parsed)
            return
        if key in self.named():
            setattr(self, key, _default(type(self), key))
        self.extra[key] = value
        if key not in self._keys:
            self._keys.append(key)

    def update(self, items: Mapping[str, Any] = (), **more) -> None:
        for key, value in {**dict(items), **more}.items():
            self[key] = value


@cache
def _named(cls: type) -> tuple[str, ...]:
    return tuple(item.name for item in fields(cls) if item.name != "extra")


def _default(cls: type, name: str):
    item = next(item for item in fields(cls) if item.name == name)
    return item.default_factory() if callable(item.default_factory) else item.default


def _unset(value) -> bool:
    """Whether a field made in code holds nothing to write (None, an empty dict, a record with no keys)."""
    return value is None or (isinstance(value, KeyedRecord) and not value.keys()) or (isinstance(value, dict) and not value)


def _as_json(value):
    if isinstance(value, KeyedRecord):
        return value.to_dict()
    if isinstance(value, dict) and any(isinstance(item, KeyedRecord) for item in value.values()):
        return {key: _as_json(item) for key, item in value.items()}
    return value


@dataclass
class DataSummary(KeyedRecord):
    """Demos a model learned from (or adapted to): enough to tell data sets apart, and how to read more of them.

    `reading` is how they were read (format and reader options, demos/formats.py), `cameras` the main camera each
    was read with; both are used by default wherever the model reads data again."""

    demos: int | None = None
    frames: int | None = None
    success_fraction: float | None = None  # None: unlabelled (target demos)
    tasks: list[str] | None = None
    conditions: list[str] | None = None
    names: list[str] | None = None
    frame_sizes: list[str] | None = None
    cameras: list[str] | None = None
    reading: dict | None = None
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass(eq=False)
class OutOfFold(KeyedRecord):
    """The held-out predictions of the folds (thresholds and the decoder are chosen on them) and how good they were.

    `logits`, `labels` and `demos` (each frame's demo index) are per frame: numpy arrays after `fit`, lists after
    `load`."""

    frames: int | None = None
    success_fraction: float | None = None
    roc_auc: float | None = None
    log_loss_raw: float | None = None
    log_loss_calibrated: float | None = None
    logits: Any = None
    labels: Any = None
    demos: Any = None
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class ThresholdChoice(KeyedRecord):
    """How one decoder's threshold was chosen: the rule, the value, and what the rule measured (in `extra`)."""

    rule: str | None = None
    value: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class Bf16Check(KeyedRecord):
    """Whether bf16 inference keeps fp32's decisions, measured once after training (training/bf16_check.py)."""

    checked: bool | None = None
    frames: int | None = None
    decision_agreement: float | None = None
    max_probability_difference: float | None = None
    reason: str | None = None  # why it was not checked
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class BackboneSummary(KeyedRecord):
    """The pretrained backbone of a model built on one: its name, where its weights came from, whether it trained."""

    name: str | None = None
    weights: dict | None = None
    finetune: Any = None
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class ValidationSummary(KeyedRecord):
    """How the training demos were held out to choose the epoch, calibration and thresholds (`mode`), and the folds."""

    mode: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass(eq=False)
class TrainingRecord(KeyedRecord):
    """How a classifier was trained (and adapted), as model.json keeps it under "training"."""

    NESTED: ClassVar[dict[str, type[KeyedRecord]]] = {
        "backbone": BackboneSummary, "validation": ValidationSummary, "out_of_fold": OutOfFold, "data": DataSummary, "extra_data": DataSummary,
        "target_data": DataSummary, "threshold": ThresholdChoice, "bf16_check": Bf16Check}
    NESTED_BY_NAME: ClassVar[dict[str, type[KeyedRecord]]] = {"thresholds": ThresholdChoice}

    config: dict[str, Any] = field(default_factory=dict)  # the training options (TrainConfig.to_dict())
    seconds: float | None = None
    image_passes: int | None = None
    time_per_image: float | None = None
    best_epoch: int | None = None
    backbone: BackboneSummary | None = None
    validation: ValidationSummary | None = None
    out_of_fold: OutOfFold | None = None
    calibration: dict | None = None
    batch_norm_statistics: str | None = None  # where the BatchNorm statistics came from
    data: DataSummary = field(default_factory=DataSummary)
    extra_data: DataSummary | None = None  # labelled episodes that are no expert demos (rollouts)
    target_data: DataSummary | None = None
    decoder_choice: dict | None = None  # the decoder the out-of-fold frames chose, and why
    threshold: ThresholdChoice | None = None  # the decoder in use's
    thresholds: dict[str, ThresholdChoice] = field(default_factory=dict)  # decoder -> its choice
    target_agreement: dict | None = None  # how often the members decide differently on the target frames
    bf16_check: Bf16Check | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def coerce(cls, value: TrainingRecord | Mapping[str, Any] | None) -> TrainingRecord:
        """`value` as a record: a record itself, one read from a dict of model.json's shape, or an empty one."""
        if value is None:
            return cls()
        return value if isinstance(value, cls) else cls.from_dict(value)

    @property
    def bf16_decision_agreement(self) -> float | None:
        """The share of training frames on which bf16 inference decided as fp32 did (None: not measured)."""
        return self.bf16_check.decision_agreement if self.bf16_check is not None else None
