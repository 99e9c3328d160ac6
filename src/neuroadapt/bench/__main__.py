"""``python -m neuroadapt.bench``: run the benchmark suite (see :mod:`neuroadapt.bench`)."""

import sys

from .core import main

if __name__ == "__main__":
    sys.exit(main())
