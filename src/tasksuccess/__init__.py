"""tasksuccess: task-success classifiers for robot manipulation, learned from a few demonstrations.

    import tasksuccess as ts
    train = ts.read_demos("data/synth")
    clf = ts.fit("t-fcn", train)
    p = clf.predict_proba(train[0].frames)
"""

import os

# Before anything loads PyTorch's OpenMP (libgomp reads this once, when it loads): threads that wait at a barrier
# sleep instead of spinning, so a fit beside one busy process took 1.27x its time alone instead of 2.53x, and alone
# no longer (benchmarks/README.md, "Threads that sleep, and training faster"). A user's own setting wins; where torch
# was imported first it has no effect (docs/training.md, "Threads").
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from tasksuccess.core.version import __version__  # noqa: F401 - tasksuccess.__version__

from tasksuccess.classifier import SuccessClassifier, load
from tasksuccess.demos import Demo, read_demo, read_demos, write_demos
from tasksuccess.ensemble import ModelEnsemble
from tasksuccess.core.errors import ConfigError, DataError, ModelFileError, TaskSuccessError
from tasksuccess.models.registry import model_names
from tasksuccess.training import TrainConfig, adapt_to_target, fit


def evaluate(classifier, demos, **options):
    """Metrics, per-demo results and timings of `classifier` on labelled `demos` (see tasksuccess.evaluation)."""
    from tasksuccess.evaluation import evaluate as run_evaluation

    return run_evaluation(classifier, demos, **options)


__all__ = [
    "ConfigError", "DataError", "Demo", "ModelEnsemble", "ModelFileError", "SuccessClassifier", "TaskSuccessError", "TrainConfig",
    "adapt_to_target", "evaluate", "fit", "load", "model_names", "read_demo", "read_demos", "write_demos",
]
