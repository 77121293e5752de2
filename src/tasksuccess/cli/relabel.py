"""`tasksuccess relabel`: a copy of a LeRobotDataset with a trained model's reward, success and P(success) per
frame."""

from __future__ import annotations

import argparse

from tasksuccess.cli.common import POSITIVE, add_inference_options


def relabel(args: argparse.Namespace) -> None:
    from tasksuccess.demos.lerobot_writer import UPLOAD_NOTE
    from tasksuccess.reward import relabel_lerobot

    done = relabel_lerobot(args.model_dir, args.dataset, args.out, reward=args.reward,
                           success_reward=args.success_reward, camera=args.camera, workers=args.workers,
                           ray_address=args.ray, backend=args.backend, precision=args.precision, threads=args.threads,
                           overwrite=args.overwrite, progress=not args.no_progress, log=print)
    print(f"relabelled {done.episodes} episodes, {done.frames} frames ({done.scored} scored now, {done.reused} by an "
          f"earlier run); next.reward: {args.reward} with success_reward {args.success_reward:g}; copy written to "
          f"{done.out}; "
          + UPLOAD_NOTE)


def add_command(commands) -> None:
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
    relabel_parser.add_argument("--success-reward", type=float, default=1.0,
                                help="the reward's scale, or progress+success's bonus (default: 1)")
    relabel_parser.add_argument("--camera", help="camera feature(s) to score (default: the one the model learned from)")
    relabel_parser.add_argument("--workers", type=POSITIVE, default=1,
                                help="episodes scored at once in local processes (default: 1)")
    relabel_parser.add_argument("--ray", metavar="ADDRESS", help="score the episodes as Ray tasks on the cluster at "
                                "ADDRESS (host:port, or auto) instead; needs tasksuccess[ray]")
    relabel_parser.add_argument("--overwrite", action="store_true", help="replace a copy relabel wrote in --out before")
    relabel_parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_inference_options(relabel_parser)
    relabel_parser.set_defaults(handler=relabel)
