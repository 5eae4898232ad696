"""``control``: run the free-floating emulator, validate its logs, characterize the servo, serve the simulator over
RTDE."""

from __future__ import annotations

import sys
from typing import Sequence

from control.cli.common import run_cli

SUBCOMMANDS = ("control.cli.run", "control.cli.validate", "control.cli.fake_ur", "control.cli.demo",
               "control.cli.view", "control.cli.characterize")


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli("control", __doc__.replace("``", "").strip(), SUBCOMMANDS, argv)


if __name__ == "__main__":
    sys.exit(main())
