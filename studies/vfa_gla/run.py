"""Study: the paper's experiment on the very flexible flying wing (paper Sec. 4.2): the
UAV study (``studies/uav_gla/run.py``, which see for the parts) on ``models/vfa.toml``.

Usage: ``python studies/vfa_gla/run.py [--quick] [--force] [--part P ...]``.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _uav_study():
    spec = importlib.util.spec_from_file_location("uav_gla_run",
                                                  HERE.parent / "uav_gla" / "run.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main(argv: list[str] | None = None) -> int:
    return _uav_study().main(argv, default_model="vfa", results=HERE / "results")


if __name__ == "__main__":
    sys.exit(main())
