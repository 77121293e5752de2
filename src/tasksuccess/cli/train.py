"""`tasksuccess train`: a success classifier trained on a folder of demos; its flags are TrainConfig's fields and
every model's own options."""

from __future__ import annotations

import argparse
from dataclasses import fields

from tasksuccess.cli.common import SEED, add_format_options, read_demos_at, threads
from tasksuccess.core.safe_outputs import check_folder
from tasksuccess.evaluation.text_tables import format_value


def train(args: argparse.Namespace) -> None:
    from tasksuccess.models.cameras import ALL_CAMERAS
    from tasksuccess.training import fit

    out = check_folder(args.out, "model", args.overwrite)
    options = {item.name: getattr(args, item.name) for item in sum(_option_fields(), [])
               if getattr(args, item.name, None) is not None}
    options["progress"] = not args.no_progress
    if args.camera is None and _reads_every_camera(args) and _model_cameras(args.model, options) == ALL_CAMERAS:
        args.camera = ALL_CAMERAS  # a model that reads every camera is given every camera the data has
    demos = read_demos_at(args, args.data)
    target = read_demos_at(args, args.target) if args.target else None
    target_validation = read_demos_at(args, args.target_val) if args.target_val else None
    extra = _labelled_episodes(args, args.add) if args.add else None
    classifier = fit(args.model, demos, extra=extra, target=target, target_validation=target_validation,
                     embedder=args.embedder, **options)
    classifier.save(out, overwrite=args.overwrite)
    record, members = classifier.training, len(classifier.networks)
    held_out = record.out_of_fold
    print(
        f"trained {classifier.display_name} on {len(demos)} demos ({record.validation.mode}, {members} "
        f"network{'s' if members > 1 else ''}): epoch {record.best_epoch} chosen, held-out ROC-AUC "
        f"{format_value(held_out.roc_auc)}, log-loss {held_out.log_loss_raw:.3f} raw / "
        f"{held_out.log_loss_calibrated:.3f} calibrated; threshold {classifier.threshold:.3f} "
        f"({record.threshold.rule}, {classifier.decoder} decoder), {record.seconds:.0f} s; saved to {out}"
    )


def _labelled_episodes(args: argparse.Namespace, paths: list[str]):
    """The labelled episodes of each --add folder, decoded when training reads them: rollouts are labelled a few
    at a time, so the unlabelled ones are left out (told by what the format states, decoding only an episode it says
    nothing of), and a folder with none is refused."""
    from tasksuccess.demos.lazy import LazyDemos
    from tasksuccess.core.errors import DataError

    entries = []
    for path in paths:
        episodes = read_demos_at(args, path)
        labelled = [entry for index, entry in enumerate(episodes.entries) if episodes.is_labelled(index)]
        if not labelled:
            raise DataError(f"{path}: holds no labelled episode ({len(episodes)} found); --add trains on labelled "
                            f"rollouts (mark some with: tasksuccess label {path})")
        print(f"added {len(labelled)} labelled episode{'s' if len(labelled) > 1 else ''} of {len(episodes)} from {path}")
        entries += labelled
    return LazyDemos(entries)


def _reads_every_camera(args: argparse.Namespace) -> bool:
    """Whether the training data's format can read all its cameras at once (camera="all")."""
    from tasksuccess.demos.formats import demo_format, detect_format

    return demo_format(detect_format(args.data) if args.format == "auto" else args.format).reads_every_camera


def _model_cameras(model: str, options: dict) -> str | None:
    from tasksuccess.models.registry import model_spec

    given = options.get("cameras")
    if given is not None:
        return given
    field = next((item for item in fields(model_spec(model).config) if item.name == "cameras"), None)
    return field.default if field is not None else None


def _option_fields() -> tuple[list, list]:
    """The fields behind train's flags: TrainConfig's, and every model's own options."""
    from tasksuccess.models.registry import model_option_fields
    from tasksuccess.training import TrainConfig

    training = [item for item in fields(TrainConfig) if item.name != "progress"]
    names = {item.name for item in training}
    return training, [item for name, item in model_option_fields().items() if name not in names]


def _add_train_options(parser: argparse.ArgumentParser) -> None:
    from tasksuccess.core.option_fields import help_text

    training, model = _option_fields()
    models = parser.add_argument_group("model options (each applies to the models whose config has it; "
                                       "see `tasksuccess models`)")
    for group, items in ((parser, training), (models, model)):
        for item in items:
            flag = "--" + item.name.replace("_", "-")
            choices = item.metadata.get("choices")
            if item.name == "augment":  # a bare --augment means "on"
                group.add_argument(flag, nargs="?", const="on", default=None, choices=choices, help=help_text(item))
            elif isinstance(item.default, bool):  # a switch: --random-init
                group.add_argument(flag, action="store_const", const=True, default=None, help=help_text(item))
            elif item.name == "seed":
                group.add_argument(flag, type=SEED, default=None, help=help_text(item))
            elif item.name == "threads":  # a number or auto, as inference's --threads
                group.add_argument(flag, type=threads, default=None, help=help_text(item))
            elif isinstance(item.default, (int, float)) and not isinstance(item.default, bool) and item.name != "threshold_rule":
                group.add_argument(flag, type=type(item.default), default=None, help=help_text(item))
            else:
                group.add_argument(flag, default=None, choices=choices, help=help_text(item))


def add_command(commands) -> None:
    train_parser = commands.add_parser("train", help="train a success classifier on a folder of demos")
    train_parser.add_argument("data", help="folder of labelled demos")
    train_parser.add_argument("--model", default="t-fcn", help="model name (see `tasksuccess models`; default: t-fcn)")
    train_parser.add_argument("--out", required=True, help="folder to save the model in")
    train_parser.add_argument("--target", help="folder of target-domain demos for domain adaptation (labels unused)")
    train_parser.add_argument(
        "--target-val", help="labelled target-domain demos for early stopping instead of the source validation set"
    )
    train_parser.add_argument("--add", action="append", metavar="ROLLOUTS",
                              help="a folder of rollout episodes (in any format the demos may be) whose labelled episodes "
                                   "(labels.csv, as `tasksuccess label` writes it) train too, with no timing target; "
                                   "unlabelled ones are skipped; repeatable")
    train_parser.add_argument("--embedder", metavar="RUN",
                              help="sequence models: a saved fcn or t-fcn model whose network embeds the frames "
                                   "(default: train one first, on the same demos)")
    train_parser.add_argument("--overwrite", action="store_true", help="replace a model already saved in --out")
    train_parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_format_options(train_parser)
    _add_train_options(train_parser)
    train_parser.set_defaults(handler=train)
