"""Demonstrations: the `Demo` noun, on-disk readers and writers, synthetic demos."""

from tasksuccess.demos.demo import Demo
from tasksuccess.demos.folder import read_demo, read_demos, write_demo, write_demos
from tasksuccess.demos.synthetic import synthesize

__all__ = ["Demo", "read_demo", "read_demos", "synthesize", "write_demo", "write_demos"]
