"""`tasksuccess demos synth | sim | show`: make demonstrations, or summarise those at a path."""

from __future__ import annotations

import argparse

from tasksuccess.cli.common import (POSITIVE, SEED, Parser, add_format_options, add_writer_option, read_demos_at,
                                    whole_number)
from tasksuccess.core.errors import ConfigError
from tasksuccess.core.safe_outputs import check_folder
from tasksuccess.demos.conditions import PRESETS, RANDOM_PREFIX, TRAIN, UNSEEN
from tasksuccess.evaluation.text_tables import format_table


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

    demos = read_demos_at(args, args.path)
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


def add_command(commands) -> None:
    demos = commands.add_parser("demos", help="make or inspect demonstrations").add_subparsers(
        dest="demos_command", required=True, metavar="ACTION", parser_class=Parser)
    synth = demos.add_parser("synth", help="write synthetic demos (no simulator) in the Kitchen folder format")
    synth.add_argument("--out", required=True, help="folder to write; must not exist or be empty")
    synth.add_argument("--demos", type=POSITIVE, default=10, help="number of demos (default: 10)")
    synth.add_argument("--condition", default=TRAIN, help=f"{TRAIN}, {UNSEEN}, a preset ({', '.join(PRESETS)}) or "
                       f"{RANDOM_PREFIX}SEED (default: {TRAIN})")
    synth.add_argument("--seed", type=SEED, default=0)
    synth.add_argument("--size", type=whole_number(16, 2048), default=96, help="frame width and height in pixels (default: 96)")
    add_writer_option(synth)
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
    add_writer_option(sim)
    sim.set_defaults(handler=demos_sim)

    show = demos.add_parser("show", help="summarise the demos at a path (any format)")
    show.add_argument("path")
    add_format_options(show)
    show.set_defaults(handler=demos_show)
