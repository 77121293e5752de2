"""The paper's protocol: plans, the grid runner and the experiment report; `make demo`'s job (experiments.make_demo)."""

from tasksuccess.experiments.plan import Cell, Plan, load_plan
from tasksuccess.experiments.runner import ExperimentRun, run_experiment, write_experiment_report

__all__ = ["Cell", "ExperimentRun", "Plan", "load_plan", "run_experiment", "write_experiment_report"]
