"""The exit codes of both command lines (``ident`` and ``control``) and of the motion functions they call.

Standard library only and no imports, so a CLI can name them before its heavy imports (:mod:`control.interrupts`).
"""

EXIT_BAD_INPUT = 2
"""Bad input: one line on stderr saying what, where and how to fix it; nothing written."""
EXIT_FAULT = 3
"""A fault during motion (lost connection, protective stop, NaN wrench, overrun): controlled stop, log kept."""
EXIT_INTERRUPTED = 130
"""Ctrl-C or SIGTERM (128 + SIGINT): controlled stop, log kept."""
