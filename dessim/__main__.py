"""``python -m dessim``: the same as the ``dessim`` command."""

import sys

from dessim.cli import main

if __name__ == "__main__":
    sys.exit(main())
