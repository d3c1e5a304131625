"""``python -m drake_mm`` is the ``drake-mm`` command."""

import sys

from drake_mm.cli import console_main

sys.exit(console_main())
