"""Where work runs: the cores this process may use, jobs inline or in local processes, a Ray session, and folders
packed into archives that travel to Ray nodes and back.

Used by the experiment grid (experiments/runner.py, experiments/ray_cluster.py) and by relabel's scoring
(reward/relabel_scoring.py); it knows nothing of either.
"""

from tasksuccess.compute.archives import pack, unpack, unpack_into
from tasksuccess.compute.pools import Inline, Processes, as_finished, cores
from tasksuccess.compute.ray_session import ray_module, ray_session

__all__ = ["Inline", "Processes", "as_finished", "cores", "pack", "ray_module", "ray_session", "unpack", "unpack_into"]
