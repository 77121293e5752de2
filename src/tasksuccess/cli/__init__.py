"""`tasksuccess ...`: a thin command-line layer over the public API."""

from __future__ import annotations

import argparse
import csv
import os
import sys
import warnings
from dataclasses import fields
from pathlib import Path

from tasksuccess.decision import decoder_names, threshold_rule_names
from tasksuccess.core.errors import ConfigError, TaskSuccessError, TaskSuccessWarning
from tasksuccess.evaluation.text_tables import format_table, format_value
from tasksuccess.core.option_fields import MAX_SEED
from tasksuccess.core.safe_outputs import check_file, check_folder, output_file


class _Parser(argparse.ArgumentParser):
    """Option errors as one line, like every other error, with where to read the options."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def _whole_number(minimum: int, maximum: int | None = None):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum or (maximum is not None and value > maximum):
            bounds = f"from {minimum} to {maximum}" if maximum is not None else f"at least {minimum}"
            raise argparse.ArgumentTypeError(f"must be {bounds}, got {value}")
        return value

    return parse


def _threads(text: str) -> int | str:
    return text if text == "auto" else POSITIVE(text)


def _is_predictions_csv(path: Path) -> bool:
    """Only a CSV that `predict` wrote may be replaced with --overwrite."""
    try:
        with open(path, encoding="utf-8") as file:
            return file.readline().startswith((PREDICTIONS_HEADER, *EARLIER_PREDICTIONS_HEADERS))
    except (OSError, UnicodeDecodeError):
        return False


# time_s: the source's timestamp (variable-rate video); decision: the model's call at its threshold, not a label
PREDICTIONS_HEADER = "frame,time_s,p_success,decision"
EARLIER_PREDICTIONS_HEADERS = ("frame,time_s,p_success,label", "frame,p_success,label")  # what earlier versions wrote
POSITIVE = _whole_number(1)
SEED = _whole_number(0, MAX_SEED)


def _read(args: argparse.Namespace, path: str, image_size: int | None = None, like=None):
    """Demos at `path` in the format the user named (or the one detected), with its reader options.

    They decode one at a time when used (at `image_size` when given), so a data set
    larger than memory can be shown, predicted and scored. With `like` (a model),
    options the user did not give are those the model was trained with.
    """
    from tasksuccess.demos import read_demos

    return read_demos(path, format=args.format, lazy=True, image_size=image_size, **_reader_options(args, path, like))


def _reader_options(args: argparse.Namespace, path: str | None = None, like=None) -> dict:
    from tasksuccess.demos.formats import options_like, reader_options

    given = {option.name: getattr(args, option.name) for option in reader_options()}
    if like is None:
        return given
    return options_like(like.training.data.reading, path, args.format, **given)


def _add_format_options(parser: argparse.ArgumentParser) -> None:
    """--format, and a flag per reader option of the registered formats (demos/formats.py), with each one's help."""
    from tasksuccess.demos import format_names
    from tasksuccess.demos.formats import reader_options

    parser.add_argument("--format", default="auto", choices=["auto", *format_names()],
                        help="data format of the demos (default: auto, detected from what is on disk)")
    for option in reader_options():
        parser.add_argument("--" + option.name.replace("_", "-"), type=option.type, help=option.help)


def _add_writer_option(parser: argparse.ArgumentParser) -> None:
    from tasksuccess.demos.formats import demo_format, writer_names

    parser.add_argument("--format", default="kitchen", choices=writer_names(),
                        help="; ".join(f"{name}: {demo_format(name).description}" for name in writer_names())
                        + " (default: kitchen)")


# ---- demos -------------------------------------------------------------------------------------


def demos_synth(args: argparse.Namespace) -> None:
    from tasksuccess.demos import write_demos
    from tasksuccess.demos.lerobot_writer import UPLOAD_NOTE
    from tasksuccess.demos.synthetic import synthesize

    out = check_folder(args.out, "demos")
    demos = synthesize(args.demos, condition=args.condition, seed=args.seed, size=args.size)
    write_demos(demos, out, format=args.format)
    print(f"wrote {len(demos)} synthetic demos ({args.condition}, seed {args.seed}) to {out}"
          + (f"; {UPLOAD_NOTE}" if args.format == "lerobot" else ""))


def demos_sim(args: argparse.Namespace) -> None:
    from tasksuccess import sim
    from tasksuccess.demos import write_demos
    from tasksuccess.demos.lerobot_writer import UPLOAD_NOTE

    if args.list:
        from tasksuccess.sim.tasks import task_named

        rows = [{"task": task, "success looks like": task_named(task).success_looks_like} for task in sim.list_tasks()]
        print(format_table(rows, ["task", "success looks like"]))
        print()
        rows = [{"condition": name, "look": description} for name, description in sim.list_conditions().items()]
        print(format_table(rows, ["condition", "look"]))
        return
    if not args.task or not args.out:
        raise ConfigError("demos sim needs --task and --out (or --list to see the tasks)")
    if "," in args.cameras and args.format == "kitchen":
        raise ConfigError("the Kitchen format holds one camera; record several with --format lerobot")
    out = check_folder(args.out, "demos")
    demos = sim.generate(
        args.task, args.demos, condition=args.condition, seed=args.seed, size=args.size, fps=args.fps,
        failures=args.failures, success_frames=args.success_frames, cameras=args.cameras,
    )
    write_demos(demos, out, format=args.format)
    print(f"wrote {len(demos)} {args.task} demos ({args.condition}, seed {args.seed}) to {out}"
          + (f"; {UPLOAD_NOTE}" if args.format == "lerobot" else ""))


def demos_show(args: argparse.Namespace) -> None:
    from tasksuccess.demos import detect_format

    demos = _read(args, args.path)
    found = detect_format(args.path) if args.format == "auto" else args.format
    rows, frames, labelled_frames, success = [], 0, 0, 0
    for demo in demos:  # one demo decoded at a time
        labelled = demo.labelled
        rows.append(
            {
                "demo": demo.name,
                "frames": len(demo),
                "success": int(demo.success.sum()) if labelled else "-",
                "success %": f"{100 * demo.success.mean():.0f}" if labelled else "-",
                "first success": demo.success_index if demo.success_index is not None else "-",
                "size": f"{demo.frames.shape[2]}x{demo.frames.shape[1]}",
                "camera": ", ".join(demo.cameras),  # the main camera first, then the views read beside it
                "fps": _fps_text(demo),
                "task": demo.task or "-",
                "condition": demo.condition or "-",
            }
        )
        frames += len(demo)
        if labelled:
            labelled_frames += len(demo)
            success += int(demo.success.sum())
    print(format_table(rows, list(rows[0])))
    fraction = f", {100 * success / labelled_frames:.1f}% success" if labelled_frames else ""
    print(f"\n{len(demos)} demos, {frames} frames{fraction} ({found} format)")


def _fps_text(demo) -> str:
    """The demo's frame rate; for a clip whose source frames are unevenly spaced, the range it really runs at."""
    text = f"{demo.fps:g}"
    if demo.metadata.get("variable_frame_rate"):
        shortest, longest = demo.metadata["frame_interval_s"]
        text += f" (variable {1 / longest:.3g}-{1 / shortest:.3g})"
    return text


# ---- models ------------------------------------------------------------------------------------


def list_models(args: argparse.Namespace) -> None:
    from tasksuccess.models.registry import model_names, model_spec

    rows = []
    for name in model_names():
        spec = model_spec(name)
        options = ", ".join(f"{item.name}={item.default}" for item in fields(spec.config))
        if spec.training_defaults:
            options += "; trains with " + ", ".join(f"{key}={value}" for key, value in spec.training_defaults.items())
        rows.append({"model": name, "reads": spec.reads, "target data": "yes" if spec.adapts_to_target else "no",
                     "options (defaults)": options, "what": spec.description})
    print(format_table(rows, ["model", "reads", "target data", "options (defaults)", "what"]))


def train(args: argparse.Namespace) -> None:
    from tasksuccess.models.cameras import ALL_CAMERAS
    from tasksuccess.training import fit

    out = check_folder(args.out, "model", args.overwrite)
    options = {item.name: getattr(args, item.name) for item in sum(_option_fields(), [])
               if getattr(args, item.name, None) is not None}
    options["progress"] = not args.no_progress
    if args.camera is None and _reads_every_camera(args) and _model_cameras(args.model, options) == ALL_CAMERAS:
        args.camera = ALL_CAMERAS  # a model that reads every camera is given every camera the data has
    demos = _read(args, args.data)
    target = _read(args, args.target) if args.target else None
    target_validation = _read(args, args.target_val) if args.target_val else None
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
    at a time, so the unlabelled ones are left out, and a folder with none is refused."""
    from tasksuccess.demos.lazy import LazyDemos
    from tasksuccess.core.errors import DataError

    entries = []
    for path in paths:
        episodes = _read(args, path)
        labelled = [entry for entry, episode in zip(episodes.entries, episodes) if episode.labelled]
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


def adapt(args: argparse.Namespace) -> None:
    from tasksuccess.classifier import load
    from tasksuccess.training.adapt import adapt_to_target

    out = check_folder(args.out, "model", args.overwrite)
    classifier = load(args.model_dir)
    target = _read(args, args.target, classifier.preprocessing.image_size, like=classifier)
    adapted = adapt_to_target(classifier, target, batch_norm=not args.keep_batch_norm, threshold_rule=args.threshold_rule)
    adapted.save(out, overwrite=args.overwrite)
    chosen = adapted.training.threshold
    rule = chosen.rule if chosen is not None else "the mean of its models' own"  # an ensemble's
    print(f"adapted {args.model_dir} to {len(target)} unlabelled demos of {args.target}: threshold "
          f"{adapted.threshold:.3f} ({rule}), BatchNorm statistics from "
          f"{'the model' if args.keep_batch_norm else 'the target frames'}; saved to {out}")


def ensemble(args: argparse.Namespace) -> None:
    from tasksuccess.classifier import SuccessClassifier
    from tasksuccess.ensemble import ModelEnsemble

    out = check_folder(args.out, "model", args.overwrite)
    combined = ModelEnsemble([SuccessClassifier.load(path) for path in args.model_dirs], threshold=args.threshold,
                             decoder=args.decoder)
    combined.save(out, overwrite=args.overwrite)
    print(f"saved {combined.display_name} ({len(combined.networks)} networks, threshold {combined.threshold:.3f}, "
          f"{combined.decoder} decoder) to {out}")


def evaluate(args: argparse.Namespace) -> None:
    from tasksuccess.evaluation import evaluate as run_evaluation

    if args.overlay:
        if args.report and Path(args.overlay).absolute() == Path(args.report).absolute():
            raise ConfigError(f"{args.overlay}: --report and --overlay need two different folders")
        check_folder(args.overlay, "overlays", args.overwrite, option="--overlay")
    classifier = _load(args)
    demos = _read(args, args.data, classifier.preprocessing.image_size, like=classifier)
    report = run_evaluation(classifier, demos, batch_size=args.batch_size, report_dir=args.report,
                            progress=not args.no_progress, overwrite=args.overwrite)
    print(report.table())
    if args.report:
        print(f"\nreport written to {args.report}")
    if args.overlay:
        from tasksuccess.label.overlay import write_overlay_videos

        write_overlay_videos(args.overlay, _read(args, args.data, like=classifier), report, overwrite=args.overwrite,
                             progress=not args.no_progress)  # the frames as stored, not at the model's size
        print(f"overlay videos of {len(report.demo_names)} demos written to {args.overlay}")


def _add_inference_options(parser: argparse.ArgumentParser) -> None:
    from tasksuccess.inference import AUTO, backend_names

    parser.add_argument("--backend", choices=(AUTO, *backend_names()), default=AUTO,
                        help="what runs the networks: auto (OpenVINO where installed for frame models, else PyTorch), "
                             "PyTorch, torch.compile'd copies, ONNX Runtime or OpenVINO")
    from tasksuccess.classifier import PRECISIONS

    parser.add_argument("--precision", choices=PRECISIONS,
                        help="inference precision (default: the model's own, saved at training)")
    parser.add_argument("--threads", type=_threads,
                        help="cores inference computes on: a number, or auto (the cores other processes leave free, "
                             "read when the model loads); default: the backend's")


def _load(args: argparse.Namespace):
    from tasksuccess.classifier import load

    return load(args.model_dir, backend=args.backend, precision=args.precision, threads=args.threads)


def export(args: argparse.Namespace) -> None:
    from tasksuccess.classifier import load

    classifier = load(args.model_dir)
    path = classifier.export_onnx(args.out, overwrite=args.overwrite)
    size = classifier.preprocessing.image_size
    print(f"wrote {path}: {classifier.display_name}, {len(classifier.networks)} network(s); input 'images' float32 "
          f"B x 3 x {size} x {size} in [0, 1] (resized bilinear with antialiasing), outputs 'member_logits' and "
          f"'success_probability'; threshold {classifier.threshold:.3f}")


def predict(args: argparse.Namespace) -> None:
    from tasksuccess.demos import read_demo

    if args.out:
        check_file(args.out, args.overwrite, made_here=_is_predictions_csv)
    if args.overlay:
        from tasksuccess.label.overlay import check_overlay_path, write_overlay_video

        if args.out and Path(args.overlay).absolute() == Path(args.out).absolute():
            raise ConfigError(f"{args.overlay}: --out and --overlay need two different files")
        check_overlay_path(args.overlay, args.overwrite)
    classifier = _load(args)
    decoder = args.decoder or classifier.decoder
    demo = _one_demo(args, _read(args, args.path, classifier.preprocessing.image_size, like=classifier))
    scored = classifier.predict_episode(demo, batch_size=args.batch_size, decoder=decoder)
    probabilities, threshold, members = scored.probability, classifier.threshold_for(decoder), len(classifier.networks)
    rows = [PREDICTIONS_HEADER.split(",") + (["uncertainty", "uncertain"] if members > 1 else [])]
    rows += [[index, f"{time:.6f}", f"{probability:.6f}", int(probability >= threshold)]
             + ([f"{scored.spread[index]:.6f}", int(scored.uncertain[index])] if members > 1 else [])
             for index, (time, probability) in enumerate(zip(demo.frame_times, probabilities))]
    if not args.out:
        csv.writer(sys.stdout).writerows(rows)
    else:
        with output_file(args.out, args.overwrite, made_here=_is_predictions_csv) as temporary:
            with open(temporary, "w", newline="", encoding="utf-8") as file:
                csv.writer(file).writerows(rows)
    if args.overlay:  # the frames as stored, not at the model's input size
        stored = read_demo(args.path, format=args.format, **_reader_options(args, args.path, like=classifier))
        write_overlay_video(args.overlay, stored, probabilities, threshold, overwrite=args.overwrite)


def _one_demo(args: argparse.Namespace, demos):
    """The demo predict scores; a dataset of several is refused with the option (or path) that picks one."""
    from tasksuccess.demos.formats import demo_format

    if len(demos) == 1:
        return demos[0]
    names = [entry.name for entry in demos.entries]
    shown = ", ".join(names) if len(names) <= 3 else f"{names[0]}, {names[1]}, ..., {names[-1]}"
    reader = demo_format(demos.reading["format"])
    if "episodes" in reader.options(reader.read):
        raise ConfigError(f"{args.path}: holds {len(names)} episodes ({shown}) and predict scores one; choose it "
                          f"with --episodes INDEX (the number in its name)")
    raise ConfigError(f"{args.path}: holds {len(names)} demos ({shown}) and predict scores one; pass the path of one")


def label(args: argparse.Namespace) -> None:
    from tasksuccess.label.server import LabelServer

    with LabelServer(args.folder, model=args.model, port=args.port, format=args.format,
                     reorganise_into=args.reorganise) as server:
        folder = server.label_folder
        print(f"labelling {len(folder.entries)} demos in {folder.folder} ({folder.format})"
              + (f" with {server.page.classifier.display_name}'s suggestions, the episodes it is least sure of "
                 "first" if args.model else ""))
        if folder.read_only:
            print(f"read-only: {folder.read_only}")
        print(f"open {server.url} in a browser; Ctrl-C stops", flush=True)
        try:
            server.serve_forever()
        except KeyboardInterrupt:
            print("stopped; the labels were saved as they were marked")


def relabel(args: argparse.Namespace) -> None:
    from tasksuccess.demos.lerobot_writer import UPLOAD_NOTE
    from tasksuccess.reward import relabel_lerobot

    done = relabel_lerobot(args.model_dir, args.dataset, args.out, reward=args.reward,
                           success_reward=args.success_reward, camera=args.camera, workers=args.workers,
                           ray_address=args.ray, backend=args.backend, precision=args.precision, threads=args.threads,
                           overwrite=args.overwrite, progress=not args.no_progress, log=print)
    print(f"relabelled {done.episodes} episodes, {done.frames} frames ({done.scored} scored now, {done.reused} by an "
          f"earlier run); next.reward: {args.reward} x {args.success_reward:g}; copy written to {done.out}; "
          + UPLOAD_NOTE)


def experiment_run(args: argparse.Namespace) -> None:
    from tasksuccess.experiments import load_plan, run_experiment
    from tasksuccess.experiments.estimate import estimate_seconds, format_duration
    from tasksuccess.experiments.runner import default_workers

    plan = load_plan(args.plan)
    if args.estimate:
        workers = args.workers or default_workers(plan)
        seconds = estimate_seconds(plan, plan.cells())
        print(f"{args.plan}: {len(plan.cells())} cells ({len(plan.models)} models x {len(plan.data.tasks)} tasks x "
              f"{len(plan.demos)} demo counts x {len(plan.seeds)} seeds); estimated {format_duration(seconds / workers)} "
              f"on this machine with {workers} worker(s) of {plan.threads} thread(s) ({format_duration(seconds)} of "
              f"one worker's time; from the quick preset's cells here, scaled by demos, epochs and pixels)")
        return
    if not args.out:
        raise ConfigError("experiment run needs --out DIR (the folder for data, cells and report)")
    run = run_experiment(plan, args.out, workers=args.workers, ray_address=args.ray, overwrite=args.overwrite,
                         progress=not args.no_progress)
    _print_experiment(run.out)
    print(f"\n{len(run.ran)} cell(s) run now, {len(run.skipped)} finished before; report: "
          f"{run.out / 'report' / 'report.html'}")


def experiment_report(args: argparse.Namespace) -> None:
    from tasksuccess.experiments import write_experiment_report

    records = write_experiment_report(args.experiment_dir)
    _print_experiment(Path(args.experiment_dir).absolute())
    print(f"\nreport of {len(records)} finished cell(s): {Path(args.experiment_dir) / 'report' / 'report.html'}")


def _print_experiment(out: Path) -> None:
    print((out / "report" / "tables.md").read_text(encoding="utf-8").split("\n", 1)[1].strip())


def experiment_preset(args: argparse.Namespace) -> None:
    from tasksuccess.experiments.plan import preset_text

    print(preset_text(args.name), end="")


# ---- parser ------------------------------------------------------------------------------------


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
            elif isinstance(item.default, (int, float)) and not isinstance(item.default, bool) and item.name != "threshold_rule":
                group.add_argument(flag, type=type(item.default), default=None, help=help_text(item))
            else:
                group.add_argument(flag, default=None, choices=choices, help=help_text(item))


def _add_demos_commands(commands) -> None:
    demos = commands.add_parser("demos", help="make or inspect demonstrations").add_subparsers(
        dest="demos_command", required=True, metavar="ACTION", parser_class=_Parser)
    synth = demos.add_parser("synth", help="write synthetic demos (no simulator) in the Kitchen folder format")
    synth.add_argument("--out", required=True, help="folder to write; must not exist or be empty")
    synth.add_argument("--demos", type=POSITIVE, default=10, help="number of demos (default: 10)")
    synth.add_argument("--condition", default="train", help="train, unseen or random:SEED (default: train)")
    synth.add_argument("--seed", type=SEED, default=0)
    synth.add_argument("--size", type=_whole_number(16, 2048), default=96, help="frame width and height in pixels (default: 96)")
    _add_writer_option(synth)
    synth.set_defaults(handler=demos_synth)

    sim = demos.add_parser("sim", help="record Meta-World expert demos with simulator labels")
    sim.add_argument("--task", help="Meta-World task, e.g. drawer-close (see --list)")
    sim.add_argument("--demos", type=int, default=5, help="number of successful demos (default: 5)")
    sim.add_argument("--condition", default="train", help="train, unseen, a preset or random:SEED (default: train)")
    sim.add_argument("--seed", type=SEED, default=0)
    sim.add_argument("--out", help="folder to write; must not exist or be empty")
    sim.add_argument("--failures", type=int, default=0, help="extra failure demos: the expert stops part-way")
    sim.add_argument("--size", type=int, default=160, help="frame width and height (default: 160)")
    sim.add_argument("--fps", type=float, default=10.0, help="recorded frames per second (default: 10)")
    sim.add_argument("--success-frames", type=int, help="frames kept after the first success (default: 15-30%% of a demo)")
    sim.add_argument("--cameras", default="main", help="cameras to record, e.g. main,top (main, left, right, top; "
                     "more than one needs --format lerobot)")
    sim.add_argument("--list", action="store_true", help="list the tasks and conditions")
    _add_writer_option(sim)
    sim.set_defaults(handler=demos_sim)

    show = demos.add_parser("show", help="summarise the demos at a path (any format)")
    show.add_argument("path")
    _add_format_options(show)
    show.set_defaults(handler=demos_show)


def _add_models_command(commands) -> None:
    models = commands.add_parser("models", help="list the models, what each reads and its options")
    models.set_defaults(handler=list_models)


def _add_train_command(commands) -> None:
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
    _add_format_options(train_parser)
    _add_train_options(train_parser)
    train_parser.set_defaults(handler=train)


def _add_adapt_command(commands) -> None:
    adapt_parser = commands.add_parser(
        "adapt", help="fit a saved model to a new scene from unlabelled demos (BatchNorm statistics, threshold)")
    adapt_parser.add_argument("model_dir")
    adapt_parser.add_argument("target", help="folder of demos of the new scene (labels unused)")
    adapt_parser.add_argument("--out", required=True, help="folder for the adapted model; must not exist or be empty")
    adapt_parser.add_argument("--overwrite", action="store_true", help="replace a model saved in --out before")
    adapt_parser.add_argument("--threshold-rule", default="auto", help="rule for the new threshold: auto (the default), "
                              f"{', '.join(threshold_rule_names())} or a number in (0, 1)")
    adapt_parser.add_argument("--keep-batch-norm", action="store_true",
                              help="keep the model's BatchNorm statistics (only the threshold changes)")
    _add_format_options(adapt_parser)
    adapt_parser.set_defaults(handler=adapt)


def _add_ensemble_command(commands) -> None:
    ensemble_parser = commands.add_parser("ensemble", help="combine saved models (of any models) into one ensemble, "
                                                           "averaged after calibration")
    ensemble_parser.add_argument("model_dirs", nargs="+", metavar="MODEL_DIR", help="two or more saved models")
    ensemble_parser.add_argument("--out", required=True, help="folder for the ensemble; must not exist or be empty")
    ensemble_parser.add_argument("--overwrite", action="store_true", help="replace a model saved in --out before")
    ensemble_parser.add_argument("--threshold", type=float, help="decision threshold (default: the logit-space mean "
                                                                 "of the models' own)")
    ensemble_parser.add_argument("--decoder", choices=decoder_names(), default="frame",
                                 help="filter: the first model's temporal filter over the averaged P(success)")
    ensemble_parser.set_defaults(handler=ensemble)


def _add_evaluate_command(commands) -> None:
    evaluate_parser = commands.add_parser("evaluate", help="metrics, plots and timings on labelled demos")
    evaluate_parser.add_argument("model_dir")
    evaluate_parser.add_argument("data", help="folder of labelled test demos")
    evaluate_parser.add_argument("--report", help="folder for metrics.json and plots")
    evaluate_parser.add_argument("--overlay", metavar="DIR", help="folder for one overlay video per demo (<demo>.mp4): "
                                 "the frames with P(success), threshold, decision and label drawn on them")
    evaluate_parser.add_argument("--overwrite", action="store_true",
                                 help="replace a report or overlay videos written in --report or --overlay before")
    evaluate_parser.add_argument("--batch-size", type=POSITIVE, default=64, help="inference batch size (default: 64)")
    evaluate_parser.add_argument("--no-progress", action="store_true")
    _add_inference_options(evaluate_parser)
    _add_format_options(evaluate_parser)
    evaluate_parser.set_defaults(handler=evaluate)


def _add_predict_command(commands) -> None:
    predict_parser = commands.add_parser("predict", help="P(success) per frame of a demo or a folder of frames, as CSV")
    predict_parser.add_argument("model_dir")
    predict_parser.add_argument("path", help="a demo folder, a folder of frames or a video file")
    predict_parser.add_argument("--out", help="CSV file to write (default: standard output)")
    predict_parser.add_argument("--overlay", metavar="VIDEO", help="also write the demo as an MP4 with P(success), "
                                "threshold, decision and label drawn on each frame")
    predict_parser.add_argument("--overwrite", action="store_true",
                                help="replace a CSV or overlay video that predict wrote before")
    predict_parser.add_argument("--batch-size", type=POSITIVE, default=64)
    predict_parser.add_argument("--decoder", choices=decoder_names(), help="default: the model's own")
    _add_inference_options(predict_parser)
    _add_format_options(predict_parser)
    predict_parser.set_defaults(handler=predict)


def _add_label_command(commands) -> None:
    label_parser = commands.add_parser("label", help="a web page on this machine for marking where success starts in "
                                                     "each demo; writes labels.csv as you mark")
    label_parser.add_argument("folder", help="the folder of demos: videos, or one folder of frames per demo")
    label_parser.add_argument("--model", metavar="RUN", help="a trained model whose P(success) curve and first "
                                                            "success frame the page shows as a suggestion; the "
                                                            "unlabelled episodes it is least sure of are listed first")
    label_parser.add_argument("--port", type=_whole_number(0, 65535), default=0,
                              help="port on 127.0.0.1 (default: a free one, printed)")
    label_parser.add_argument("--reorganise", metavar="OUT", help="also copy each labelled folder of frames into the "
                                                                   "Kitchen layout in OUT (<demo>/Non-success, Success)")
    from tasksuccess.demos import format_names

    label_parser.add_argument("--format", default="auto", choices=["auto", *format_names()],
                              help="data format of the demos (default: auto, detected from what is on disk)")
    label_parser.set_defaults(handler=label)


def _add_relabel_command(commands) -> None:
    from tasksuccess.reward.function import reward_description, reward_names

    relabel_parser = commands.add_parser("relabel", help="copy a LeRobotDataset with a trained model's reward, "
                                                         "success and P(success) per frame")
    relabel_parser.add_argument("model_dir", metavar="RUN", help="a trained model (or ensemble)")
    relabel_parser.add_argument("dataset", metavar="DATASET", help="a LeRobotDataset v3.0 or v2.1 folder (only read)")
    relabel_parser.add_argument("--out", required=True, help="folder for the copy, in the dataset's own layout "
                                "(v3.0 or v2.1); rerunning a killed relabel with the same --out resumes it")
    shapes = "; ".join(f"{name}: {reward_description(name)}" for name in reward_names())
    relabel_parser.add_argument("--reward", choices=reward_names(), default="binary",
                                help=f"next.reward, with success_reward = --success-reward: {shapes} (default: binary)")
    relabel_parser.add_argument("--success-reward", type=float, default=1.0, help="the reward's scale (default: 1)")
    relabel_parser.add_argument("--camera", help="camera feature(s) to score (default: the one the model learned from)")
    relabel_parser.add_argument("--workers", type=POSITIVE, default=1,
                                help="episodes scored at once in local processes (default: 1)")
    relabel_parser.add_argument("--ray", metavar="ADDRESS", help="score the episodes as Ray tasks on the cluster at "
                                "ADDRESS (host:port, or auto) instead; needs tasksuccess[ray]")
    relabel_parser.add_argument("--overwrite", action="store_true", help="replace a copy relabel wrote in --out before")
    relabel_parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_inference_options(relabel_parser)
    relabel_parser.set_defaults(handler=relabel)


def _add_experiment_commands(commands) -> None:
    experiment = commands.add_parser("experiment", help="the paper's grid: models x tasks x demo counts x seeds, "
                                                        "resumable, with an HTML report").add_subparsers(
        dest="experiment_command", required=True, metavar="SUBCOMMAND", parser_class=_Parser)
    run_parser = experiment.add_parser("run", help="run every cell of a plan not yet finished, then write the report")
    run_parser.add_argument("plan", help="a plan file (.toml, .yaml) or a preset: quick, paper")
    run_parser.add_argument("--out", help="the experiment folder (rerunning the command resumes it)")
    run_parser.add_argument("--workers", type=POSITIVE, help="cells at once in local processes (default: the cores "
                                                             "divided by the plan's threads per cell)")
    run_parser.add_argument("--ray", metavar="ADDRESS", help="run the cells as Ray tasks on the Ray cluster at ADDRESS "
                                                             "(host:port, or auto); needs tasksuccess[ray]")
    run_parser.add_argument("--overwrite", action="store_true",
                            help="recompute finished cells whose settings the plan changed")
    run_parser.add_argument("--estimate", action="store_true", help="say how many cells and how long, run nothing")
    run_parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    run_parser.set_defaults(handler=experiment_run)
    report_parser = experiment.add_parser("report", help="(re)write report.html, tables.md, cells.csv and cells.json")
    report_parser.add_argument("experiment_dir")
    report_parser.set_defaults(handler=experiment_report)
    preset_parser = experiment.add_parser("preset", help="print a preset plan, to copy and edit")
    preset_parser.add_argument("name", choices=("quick", "paper"))
    preset_parser.set_defaults(handler=experiment_preset)


def _add_export_command(commands) -> None:
    export_parser = commands.add_parser("export", help="write a trained model as an ONNX file")
    export_parser.add_argument("model_dir")
    export_parser.add_argument("--format", choices=("onnx",), default="onnx")
    export_parser.add_argument("--out", required=True, help="the .onnx file to write")
    export_parser.add_argument("--overwrite", action="store_true", help="replace an ONNX file export wrote before")
    export_parser.set_defaults(handler=export)


def build_parser() -> argparse.ArgumentParser:
    from tasksuccess import __version__

    parser = _Parser(prog="tasksuccess", description="Task-success classifiers for robot manipulation.")
    parser.add_argument("--version", action="version", version=f"tasksuccess {__version__}")
    parser.add_argument("--debug", action="store_true", help="show a full traceback on errors")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)
    _add_demos_commands(commands)
    _add_models_command(commands)
    _add_train_command(commands)
    _add_adapt_command(commands)
    _add_ensemble_command(commands)
    _add_evaluate_command(commands)
    _add_predict_command(commands)
    _add_label_command(commands)
    _add_relabel_command(commands)
    _add_experiment_commands(commands)
    _add_export_command(commands)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Our own warnings as one plain line; others as Python prints them."""
    if issubclass(category, TaskSuccessWarning):
        print(f"tasksuccess: warning: {message}", file=sys.stderr)
    else:
        _python_show_warning(message, category, filename, lineno, file, line)


_python_show_warning = warnings.showwarning


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    warnings.showwarning = _show_warning
    try:
        args.handler(args)
        sys.stdout.flush()
    except TaskSuccessError as error:
        if args.debug:
            raise
        print(f"tasksuccess: error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("tasksuccess: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `tasksuccess predict ... | head` closed the pipe: stop quietly, as cat does
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 141
    finally:
        warnings.showwarning = _python_show_warning
    return 0


if __name__ == "__main__":
    sys.exit(main())
