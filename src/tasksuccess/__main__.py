import sys

from tasksuccess.cli import main

sys.exit(main())
