"""``ident``: move the mock-up through identification sweeps and fit its inertial and damping parameters."""

from __future__ import annotations

import sys
from typing import Sequence

from control.cli.common import run_cli

SUBCOMMANDS = ("ident.cli.sweep", "ident.cli.fit", "ident.cli.excite")


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli("ident", __doc__.replace("``", "").strip(), SUBCOMMANDS, argv)


if __name__ == "__main__":
    sys.exit(main())
