"""``python -m ident.cli``: the ``ident`` command."""

import sys

from ident.cli import main

sys.exit(main())
