"""`tasksuccess ensemble`: saved models (of any models) combined into one ensemble, averaged after calibration."""

from __future__ import annotations

import argparse

from tasksuccess.core.safe_outputs import check_folder
from tasksuccess.decision import decoder_names


def ensemble(args: argparse.Namespace) -> None:
    from tasksuccess.classifier import SuccessClassifier
    from tasksuccess.ensemble import ModelEnsemble

    out = check_folder(args.out, "model", args.overwrite)
    combined = ModelEnsemble([SuccessClassifier.load(path) for path in args.model_dirs], threshold=args.threshold,
                             decoder=args.decoder)
    combined.save(out, overwrite=args.overwrite)
    print(f"saved {combined.display_name} ({len(combined.networks)} networks, threshold {combined.threshold:.3f}, "
          f"{combined.decoder} decoder) to {out}")


def add_command(commands) -> None:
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
