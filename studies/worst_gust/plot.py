"""Plots of the worst-gust study: reads ``results/<model>.json`` (``run.py``), writes
``<model>_peaks.png``: peak tip deflection and root bending moment vs the gust gradient H,
open and closed loop, ROM (lines), full linear (dashed), full nonlinear (markers), with
the worst H of each model marked.

``python studies/worst_gust/plot.py [--results DIR]``
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
METRICS = (("tip_z", "peak tip deflection [m]", 1.0),
           ("root_moment", "peak root bending moment [kN m]", 1e-3))
COLOURS = {"open": "C0", "closed": "C3"}


def plot(data: dict, path: Path) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    sw = data["sweeps"]
    for ax, (m, label, sc) in zip(axes, METRICS, strict=True):
        for lp, col in COLOURS.items():
            if f"rom/{lp}" not in sw:
                continue
            r = sw[f"rom/{lp}"]
            ax.plot(r["gradients"], sc * np.asarray(r["peaks"][m]), color=col, lw=1.5,
                    label=f"{lp} loop, ROM")
            if f"linear/{lp}" in sw:
                q = sw[f"linear/{lp}"]
                ax.plot(q["gradients"], sc * np.asarray(q["peaks"][m]), color=col, lw=1.0,
                        ls="--", label=f"{lp} loop, full linear")
            if f"nonlinear/{lp}" in sw:
                q = sw[f"nonlinear/{lp}"]
                ax.plot(q["gradients"], sc * np.asarray(q["peaks"][m]), "o", color=col,
                        ms=5, mfc="none", label=f"{lp} loop, full nonlinear")
            for w in data["worst"]:
                if w["loop"] == lp and w["metric"] == m:
                    ax.axvline(w["rom_gradient"], color=col, lw=0.6, alpha=0.5)
        ax.set_xlabel("gust gradient H [m]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    c = data["condition"]
    fig.suptitle(f"{data['model']}: worst 1-cos gust, U = {c['speed']:g} m/s, "
                 f"rho = {c['rho']:g} kg/m^3 ({data['amplitude']['kind']} amplitude)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--results", type=Path, default=HERE / "results")
    args = ap.parse_args(argv)
    files = sorted(f for f in args.results.glob("*.json") if f.name != "summary.json")
    if not files:
        print(f"{args.results}: no results; run run.py first", file=sys.stderr)
        return 1
    for f in files:
        out = args.results / f"{f.stem}_peaks.png"
        plot(json.loads(f.read_text()), out)
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
