"""`tasksuccess experiment run | report | preset`: the paper's grid of models x tasks x demo counts x seeds,
resumable, with an HTML report."""

from __future__ import annotations

import argparse
from pathlib import Path

from tasksuccess.cli.common import POSITIVE, Parser
from tasksuccess.core.errors import ConfigError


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


def add_command(commands) -> None:
    experiment = commands.add_parser("experiment", help="the paper's grid: models x tasks x demo counts x seeds, "
                                                        "resumable, with an HTML report").add_subparsers(
        dest="experiment_command", required=True, metavar="SUBCOMMAND", parser_class=Parser)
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
