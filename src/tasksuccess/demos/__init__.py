"""Demonstrations: the `Demo` noun, on-disk formats (one reader file each), synthetic demos.

Importing this package registers every format; `read_demos(path, format="auto")`
detects which one a path holds, in the order imported below: the more specific
layouts first (a MIME demo folder also holds videos), the Kitchen folder layout
last, since it accepts any folder.
"""

from tasksuccess.demos.demo import Demo

# isort: off
from tasksuccess.demos import lerobot  # noqa: F401
from tasksuccess.demos import rlds  # noqa: F401
from tasksuccess.demos import mime  # noqa: F401
from tasksuccess.demos import video  # noqa: F401
from tasksuccess.demos import folder  # noqa: F401
# isort: on
from tasksuccess.demos.folder import write_demo
from tasksuccess.demos.formats import detect_format, format_names, read_demo, read_demos, write_demos
from tasksuccess.demos.synthetic import synthesize

__all__ = ["Demo", "detect_format", "format_names", "read_demo", "read_demos", "synthesize", "write_demo", "write_demos"]
