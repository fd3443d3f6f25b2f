"""Whether the command line's SIGINT handler fired (CasADi turns a KeyboardInterrupt inside
IDAS into a failed solve: code that catches failed solves checks this before going on)."""

from __future__ import annotations

import threading

#: Set by the ``casgla`` command's SIGINT handler, cleared when it is installed.
FIRED = threading.Event()
