"""Plots of the robustness study: reads ``results/summary.json`` (``run.py``), writes
``robustness.png``: per envelope point the closed-loop stability (max real part), γ open
and closed loop, the disk margin α and phase margin at the flap input, and the worst
1-cos tip peak open and closed loop.

``python studies/robustness/plot.py [--results DIR]``
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from casgla.io import load_results  # noqa: E402

HERE = Path(__file__).resolve().parent


def _v(x):
    return np.nan if x is None else x


def plot(s: dict, path: Path) -> None:
    pts = s["points"]
    lab = [p["label"] for p in pts]
    x = np.arange(len(pts))
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    a = ax[0, 0]
    # the largest real part of an unstable eigenvalue that is not a lateral mode the
    # symmetric loop shares with the open loop (0: none), open and closed loop
    for k, (key, col) in enumerate((("open_loop", "C0"), ("closed_loop", "C3"))):
        mr = []
        for p in pts:
            lat = {tuple(v) for v in p[key]["lateral"]}
            sym = [v[0] for v in p[key]["unstable"] if tuple(v) not in lat]
            mr.append(max(sym, default=0.0))
        a.bar(x + (k - 0.5) * 0.38, mr, width=0.38, color=col,
              label=key.replace("_", " "))
    a.axhline(0, color="k", lw=0.8)
    a.set_ylabel("unstable non-lateral mode: Re λ [1/s]")
    a.legend(fontsize=7)
    a = ax[0, 1]
    a.plot(x, [_v(p["gamma_open"]) for p in pts], "o-", label="open loop")
    a.plot(x, [_v(p["gamma"]) for p in pts], "s-", label="closed loop (full linear)")
    a.axhline(s["design_condition"]["gamma"], color="k", ls=":", lw=0.8,
              label="design γ (ROM)")
    a.set_ylabel("γ: gust → [tip; K_c δ̈]")
    a.legend(fontsize=7)
    a = ax[1, 0]
    dm = [p["disk_margin"] or {} for p in pts]
    a.plot(x, [_v(d.get("alpha")) for d in dm], "o-", color="C4", label="α")
    a.set_ylabel("disk margin α [-]")
    b = a.twinx()
    b.plot(x, [_v(d.get("phase_margin_deg")) for d in dm], "s--", color="C1",
           label="phase margin")
    b.set_ylabel("disk phase margin [deg]")
    a = ax[1, 1]
    a.plot(x, [p["peaks"].get("open", {}).get("tip_z", np.nan) for p in pts], "o-",
           label="open loop")
    a.plot(x, [p["peaks"].get("closed", {}).get("tip_z", np.nan) for p in pts], "s-",
           label="closed loop")
    a.set_ylabel("worst CS-25 1-cos tip peak [m]")
    a.legend(fontsize=7)
    for a in ax.ravel():
        a.set_xticks(x, lab, rotation=20, fontsize=8)
        a.grid(alpha=0.3)
    dc = s["design_condition"]
    fig.suptitle(f"{s['model']}: controller designed at U = {dc['speed']:g} m/s "
                 f"(nominal mass), full linear loops", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--results", type=Path, default=HERE / "results")
    args = ap.parse_args(argv)
    try:
        s = load_results(args.results)["summary"]
    except FileNotFoundError as exc:
        print(exc, file=sys.stderr)
        return 1
    out = args.results / "robustness.png"
    plot(s, out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
