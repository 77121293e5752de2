"""Demonstrations: the `Demo` noun, on-disk formats (one reader file each), synthetic demos.

Importing this package registers every format; `read_demos(path, format="auto")`
detects which one a path holds by each format's own `priority` (in its file): the
more specific layouts first (a MIME demo folder also holds videos), the Kitchen
folder layout last, since it accepts any folder. The order of the imports below
plays no part.
"""

from tasksuccess.demos import kitchen, lerobot, mime, rlds, video  # noqa: F401  (each registers its format)
from tasksuccess.demos.demo import Demo
from tasksuccess.demos.kitchen import write_demo
from tasksuccess.demos.formats import detect_format, format_names, read_demo, read_demos, write_demos
from tasksuccess.demos.synthetic import synthesize

__all__ = ["Demo", "detect_format", "format_names", "read_demo", "read_demos", "synthesize", "write_demo", "write_demos"]
