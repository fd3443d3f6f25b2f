"""Plot of the swept-wing study: reads ``results/summary.json``, writes ``swept_wing.png``.

``python studies/swept_wing/plot.py [--results DIR]``: divergence speed vs sweep angle
(casgla's exact linear divergence and the independent Ritz-Galerkin model; sweep angles
without divergence are marked at the top) with the embedded wing's flutter speeds.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from casgla.io import load_results  # noqa: E402

HERE = Path(__file__).resolve().parent


def plot(summary: dict, ax=None):
    """Divergence vs sweep and the flutter speeds on ``ax``."""
    ax = ax or plt.gca()
    pts = summary["divergence_vs_sweep"]
    for key, style, label in (("casgla", "o-", "casgla (exact linear divergence)"),
                              ("galerkin", "s--", "independent Ritz-Galerkin")):
        ok = [(p["sweep_deg"], p[key]) for p in pts if p[key] is not None]
        ax.plot([s for s, _ in ok], [u for _, u in ok], style, label=label, mfc="none")
    top = 150.0
    none = [p["sweep_deg"] for p in pts if p["casgla"] is None]
    if none:
        ax.plot(none, [top] * len(none), "^", color="C0", label="no divergence")
    for name, marker in (("zero_aoa", "*"), ("nominal", "P")):
        f = summary["flutter_sweeps"][name]["flutter"]
        if f is not None:
            ax.plot([summary["model_sweep_deg"]], [f["speed"]], marker, markersize=11,
                    label=f"swept_hale flutter ({name.replace('_', ' ')}), {f['label']}")
    ax.set_ylim(0.0, top * 1.05)
    ax.set_xlabel("sweep angle [deg] (back positive)")
    ax.set_ylabel("speed [m/s]")
    ax.set_title("swept_hale family: divergence vs sweep", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--results", type=Path, default=HERE / "results")
    args = ap.parse_args(argv)
    summary = load_results(args.results)["summary"]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    plot(summary, ax)
    fig.tight_layout()
    out = args.results / "swept_wing.png"
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
