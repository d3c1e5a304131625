"""``python -m drake_mm.docs`` (:func:`drake_mm.docs.cli.main`)."""

import sys

if __name__ == "__main__":
    from drake_mm.docs.cli import main

    sys.exit(main())
