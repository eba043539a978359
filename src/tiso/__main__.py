"""Run the command line: python -m tiso."""

import sys

from .cli import main

sys.exit(main())
