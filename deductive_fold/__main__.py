"""``python -m deductive_fold``: the same as the ``deductive-fold`` console script."""

import sys

from .cli.main import main

if __name__ == "__main__":
    sys.exit(main())
