"""``python -m neuroadapt.studies.bench``: run the benchmark suite (see :mod:`neuroadapt.studies.bench`)."""

import sys

from .core import main

if __name__ == "__main__":
    sys.exit(main())
