"""``python -m hexkit``: the ``hexkit`` command (:func:`hexkit.cli.main`)."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
