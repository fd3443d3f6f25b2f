"""Figures of the free-flight GLA study from its saved results (``run.py`` first).

* ``<part>_gusts.png`` (parts ``paper``, ``weighted`` and ``rigid``): open vs closed tip
  displacement relative to the body and flap angle of the full nonlinear aircraft, 1-cos
  gust and Von Kármán turbulence (the paper's figures);
* ``<part>_rigid.png``: the rigid-body trajectory deviation (altitude, pitch, normal load
  factor) under the 1-cos gust;
* ``kc.png``: the K_c trade-off: tip reduction, flap use and altitude deviation vs K_c.

Usage: ``python studies/uav_gla/plot.py [--results DIR]``.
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

STYLE = {"open": ("k", "-"), "riccati": ("tab:red", "--"), "lmi": ("tab:blue", "-."),
         "constrained": ("tab:green", ":")}


def _series(npz: dict, gust: str, model: str) -> dict[str, dict[str, np.ndarray]]:
    out: dict[str, dict[str, np.ndarray]] = {}
    for key, v in npz.items():
        g, m, k, f = key.split("__")
        if g == gust and m == model:
            out.setdefault(k, {})[f] = v
    return out


def gusts_figure(npz: dict, title: str, path: Path) -> Path:
    fig, ax = plt.subplots(2, 2, figsize=(10, 6.5), sharex="col")
    for j, gust in enumerate(("one_minus_cosine", "von_karman")):
        s = _series(npz, gust, "nonlinear") or _series(npz, gust, "linear")
        for k, d in s.items():
            c, ls = STYLE.get(k, ("gray", "-"))
            ax[0, j].plot(d["t"], d["tip_z"], color=c, ls=ls, label=k)
            if k != "open":
                ax[1, j].plot(d["t"], np.rad2deg(d["delta"]), color=c, ls=ls, label=k)
        ax[0, j].set_title({"one_minus_cosine": "1-cos gust",
                            "von_karman": "Von Kármán turbulence"}[gust])
        ax[0, j].set_ylabel("tip z relative to the body [m]")
        ax[1, j].set_ylabel("flap angle [deg]")
        ax[1, j].set_xlabel("t [s]")
        ax[0, j].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def rigid_figure(npz: dict, title: str, path: Path) -> Path:
    s = _series(npz, "one_minus_cosine", "nonlinear") or _series(npz, "one_minus_cosine",
                                                                 "linear")
    fig, ax = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    for k, d in s.items():
        c, ls = STYLE.get(k, ("gray", "-"))
        for a, (nm, scale, lab) in zip(ax, (("altitude", 1.0, "altitude increment [m]"),
                                            ("pitch", np.rad2deg(1.0), "pitch [deg]"),
                                            ("load_factor", 1.0, "load factor increment [-]")),
                                       strict=True):
            if nm in d:
                a.plot(d["t"], scale * d[nm], color=c, ls=ls, label=k)
            a.set_ylabel(lab)
    ax[0].legend(fontsize=8)
    ax[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def kc_figure(kc: dict, path: Path) -> Path:
    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    for wgt, tr in kc["tradeoffs"].items():
        pts = tr["points"]
        K = np.array([p["Kc"] for p in pts])
        for model, mk in (("rom", "o"), ("linear", "s"), ("nonlinear", "^")):
            key = f"one_minus_cosine/{model}"
            sel = [i for i, p in enumerate(pts) if key in p["results"]]
            if not sel:
                continue
            r = [pts[i]["results"][key] for i in sel]
            lab = f"{'flat' if wgt == 'none' else 'Von Kármán'} gust, {model}"
            ls = "-" if wgt == "none" else "--"
            ax[0].semilogx(K[sel], [100 * x["tip_peak_reduction"] for x in r], ls=ls,
                           marker=mk, label=lab)
            ax[1].semilogx(K[sel], [np.rad2deg(x["delta_max"]) for x in r], ls=ls, marker=mk)
            if "altitude_open" in r[0]:
                ax[2].semilogx(K[sel], [x["altitude_closed"] / x["altitude_open"] for x in r],
                               ls=ls, marker=mk)
    ax[0].axhline(0.0, color="k", lw=0.5)
    ax[0].set_ylabel("1-cos peak tip reduction [%]")
    ax[1].set_ylabel("max |flap| [deg]")
    ax[2].set_ylabel("peak altitude deviation, closed / open [-]")
    for a in ax:
        a.set_xlabel("K_c [-]")
    ax[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--results", type=Path,
                    default=Path(__file__).resolve().parent / "results")
    args = ap.parse_args(argv)
    res = args.results
    made = []
    for part in ("paper", "weighted", "rigid"):
        js, npz = res / f"{part}.json", res / f"{part}.npz"
        if js.exists() and npz.exists():
            meta = json.loads(js.read_text())
            with np.load(npz) as d:
                arrays = {k: d[k] for k in d.files}
            name = meta["model"]
            made.append(gusts_figure(arrays, f"{name}: {part}", res / f"{part}_gusts.png"))
            made.append(rigid_figure(arrays, f"{name}: {part}, 1-cos gust",
                                     res / f"{part}_rigid.png"))
    if (res / "kc.json").exists():
        made.append(kc_figure(json.loads((res / "kc.json").read_text())["result"],
                              res / "kc.png"))
    if not made:
        print(f"no results in {res}: run run.py first", file=sys.stderr)
        return 1
    for m in made:
        print(f"wrote {m}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
