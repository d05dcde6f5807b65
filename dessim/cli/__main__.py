"""``python -m dessim.cli``: the same as ``dessim``."""

import sys

from dessim.cli import main

if __name__ == "__main__":
    sys.exit(main())
