"""``python -m drake_mm.studies.sweep SWEEP.yaml --out DIR ...`` is ``drake-mm sweep``
(:func:`drake_mm.studies.sweep.cli.main`)."""

import sys

if __name__ == "__main__":
    from drake_mm.studies.sweep.cli import main

    sys.exit(main())
