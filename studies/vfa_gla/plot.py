"""Figures of the flying-wing GLA study (``studies/uav_gla/plot.py`` on ``vfa_gla/results``).

Usage: ``python studies/vfa_gla/plot.py``.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    spec = importlib.util.spec_from_file_location("uav_gla_plot",
                                                  HERE.parent / "uav_gla" / "plot.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.main(argv if argv is not None else ["--results", str(HERE / "results")])


if __name__ == "__main__":
    sys.exit(main())
