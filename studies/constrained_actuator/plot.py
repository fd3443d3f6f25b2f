"""Figures of the constrained-actuator study from ``results/*.json`` (computes nothing).

* ``fronts.png``: 1-cos tip-peak and tip-RMS reduction against δ_max (one panel per δ̇_max
  fraction) for the three approaches;
* ``gamma_cost.png``: γ of the energy-to-peak design over the δ_max × δ̇_max grid;
* ``hinge.png``: γ and tip-peak reduction against the hinge-moment limit.

Usage: ``python studies/constrained_actuator/plot.py [--results DIR]``.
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
APPROACHES = (("lmi_e2p", "(a) LMI, energy-to-peak bounds", "C0", "o"),
              ("weighted", "(b) weighted H∞ (1-cos tuned)", "C1", "s"),
              ("saturated", "(c) unconstrained, saturated", "C2", "^"),
              ("saturated_aw", "(c) saturated + anti-windup", "C3", "v"))


def _value(pt, name, key):
    r = pt.get(name, {})
    return r.get(key, np.nan) if isinstance(r, dict) else np.nan


def plot_fronts(grid: dict, path: Path) -> Path:
    fr = grid["fractions"]
    pts = grid["points"]
    fig, axes = plt.subplots(2, len(fr), figsize=(3.0 * len(fr), 5.6), sharex=True,
                             sharey="row")
    for j, g in enumerate(fr):
        row = sorted((p for p in pts if np.isclose(p["g"], g)), key=lambda p: p["f"])
        f = [p["f"] for p in row]
        for name, label, col, mk in APPROACHES:
            for i, key in enumerate(("tip_peak_reduction", "tip_rms_reduction")):
                v = [100 * _value(p, name, key) for p in row]
                axes[i, j].plot(f, v, marker=mk, color=col,
                                label=label if i == j == 0 else None, ms=4)
        axes[0, j].set_title(f"δ̇_max = {g:g} × peak")
        axes[1, j].set_xlabel("δ_max / unconstrained peak")
    ref = grid["reference"]
    for i, key in enumerate(("tip_peak_reduction", "tip_rms_reduction")):
        for ax in axes[i]:
            ax.axhline(100 * ref[key], color="k", lw=0.7, ls="--")
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("tip peak reduction [%]")
    axes[1, 0].set_ylabel("tip RMS reduction [%]")
    fig.legend(loc="lower center", ncol=4, fontsize=8)
    fig.suptitle("Patil wing ROM, 1-cos gust: limits applied as saturation "
                 "(dashed: unconstrained, unlimited)", fontsize=9)
    fig.tight_layout(rect=(0, 0.06, 1, 0.96))
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_gamma(grid: dict, path: Path) -> Path:
    fr = np.asarray(grid["fractions"])
    G = np.full((fr.size, fr.size), np.nan)
    for p in grid["points"]:
        i, j = int(np.argmin(abs(fr - p["f"]))), int(np.argmin(abs(fr - p["g"])))
        G[i, j] = _value(p, "lmi_e2p", "gamma")
    fig, ax = plt.subplots(figsize=(4.8, 4))
    im = ax.imshow(G.T / grid["reference"]["gamma"], origin="lower", cmap="viridis",
                   extent=(fr[0], fr[-1], fr[0], fr[-1]), aspect="auto")
    fig.colorbar(im, ax=ax, label="γ / γ unconstrained")
    ax.set_xlabel("δ_max / unconstrained 1-cos peak")
    ax.set_ylabel("δ̇_max / unconstrained 1-cos peak")
    ax.set_title("cost of the limits in γ, (a)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_hinge(hinge: dict, path: Path) -> Path:
    pts = [p for p in hinge["points"] if "gamma" in p]
    h = [p["fraction"] for p in pts]
    fig, ax = plt.subplots(1, 2, figsize=(8, 3.2))
    ax[0].plot(h, [p["gamma"] for p in pts], "o-")
    ax[0].set_ylabel("γ")
    ax[1].plot(h, [100 * p["tip_peak_reduction"] for p in pts], "o-")
    ax[1].set_ylabel("tip peak reduction [%]")
    for a in ax:
        a.set_xlabel("hinge limit / unconstrained worst-case hinge peak")
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def table(grid: dict) -> str:
    """Markdown table of the grid: per (δ_max, δ̇_max) fraction, tip peak / RMS reduction [%]
    of each approach, γ of (a) and its largest limit slack."""
    head = ("| δ_max | δ̇_max | (a) γ | (a) slack δ/δ̇ % | (a) peak/RMS % | (b) peak/RMS % | "
            "(c) peak/RMS % | (c)+AW peak/RMS % |")
    lines = [head, "|" + "---|" * 8]

    def pr(p, name):
        r = p.get(name, {})
        if "tip_peak_reduction" not in r:
            return "—"
        return f"{100 * r['tip_peak_reduction']:.1f} / {100 * r['tip_rms_reduction']:.1f}"

    for p in sorted(grid["points"], key=lambda p: (p["f"], p["g"])):
        a = p.get("lmi_e2p", {})
        sl = "/".join(f"{100 * x['slack']:.0f}" for x in a.get("limits", []))
        g = f"{a['gamma']:.3f}" if "gamma" in a else "failed"
        lines.append(f"| {p['f']:.2f} | {p['g']:.2f} | {g} | {sl} | {pr(p, 'lmi_e2p')} | "
                     f"{pr(p, 'weighted')} | {pr(p, 'saturated')} | {pr(p, 'saturated_aw')} |")
    return "\n".join(lines)


def summary(grid: dict) -> str:
    """The grid's findings as numbers (the README quotes them): bound slack and the worst-
    input check of (a), who wins on the tip peak and RMS, what the anti-windup changes,
    where (b) exists and whether its worst case meets the limits, where (c) rides a stop."""
    pts = grid["points"]
    out = []
    a = [p["lmi_e2p"] for p in pts if "gamma" in p.get("lmi_e2p", {})]
    gam = [r["gamma"] for r in a]
    out.append(f"(a) solved at {len(a)} of {len(pts)} points; gamma {min(gam):.3f}-"
               f"{max(gam):.3f} (reference {grid['reference']['gamma']:.4f})")
    act = [lim for r in a for lim in r["limits"] if lim["active"]]
    sl = [lim["slack"] for lim in act]
    met = all(lim["worst_peak"] <= lim["limit"] * (1 + 1e-9) for r in a for lim in r["limits"])
    out.append(f"(a) active bounds {len(act)}: slack {100 * min(sl):.1f}-{100 * max(sl):.1f} "
               f"%, {sum(x > 0.1 for x in sl)} above 10 %; bounds met: {met}")
    ratios = [w["simulated_peak"] / w["gramian_peak"] for r in a
              for w in r["worst_input"].values()]
    out.append(f"(a) worst-input simulation / Gramian peak: {min(ratios):.3f}-{max(ratios):.3f} "
               f"over {len(ratios)} checks; limiter engaged (limited_fraction > 0) at "
               f"{sum(r['limited_fraction'] > 0 for r in a)} points")
    names = [k for k, *_ in APPROACHES]
    for key in ("tip_peak_reduction", "tip_rms_reduction"):
        wins = dict.fromkeys(names, 0)
        for p in pts:
            vals = {k: p[k][key] for k in names if key in p.get(k, {})}
            wins[max(vals, key=vals.get)] += 1
        out.append(f"best {key}: " + ", ".join(f"{k} {v}" for k, v in wins.items())
                   + f" ((c) with or without anti-windup: "
                   f"{wins['saturated'] + wins['saturated_aw']})")
    d = [(p["f"], p["g"], 100 * (p["saturated_aw"]["tip_rms_reduction"]
                                  - p["saturated"]["tip_rms_reduction"])) for p in pts]
    up = [x for x in d if x[2] > 1]
    down = [x for x in d if x[2] < -1]
    out.append(f"anti-windup on the RMS reduction: +{min(x[2] for x in up):.1f} to "
               f"+{max(x[2] for x in up):.1f} points at {len(up)} points "
               f"{[x[:2] for x in up]}; < 1 point at {len(d) - len(up) - len(down)}; "
               f"costs at {len(down)} {[(x[0], x[1], round(x[2], 1)) for x in down]}"
               if up else "anti-windup: no gain above 1 point")
    b = [p for p in pts if "gamma" in p.get("weighted", {})]
    beats = sum(p["weighted"]["tip_peak_reduction"] > p["lmi_e2p"]["tip_peak_reduction"]
                for p in b if "gamma" in p.get("lmi_e2p", {}))
    exceed = [max(p["weighted"]["worst"]["delta"] / p["delta_max"],
                  p["weighted"]["worst"]["delta_dot"] / p["rate_max"]) for p in b]
    out.append(f"(b) meets the limits at {len(b)} points, beats (a) on the peak at {beats}; "
               f"its worst case exceeds a limit at {sum(x > 1 for x in exceed)} "
               f"(up to {max(exceed):.1f}x)" if b else "(b) meets the limits nowhere")
    lock = [(p["f"], p["g"], round(p["saturated"]["limited_fraction"], 2),
             round(100 * p["saturated"]["tip_rms_reduction"], 1)) for p in pts
            if p["saturated"]["tip_rms_reduction"] < 0]
    out.append(f"(c) loses the RMS (reduction < 0) at {len(lock)} points "
               f"(f, g, limited fraction, RMS %): {lock}")
    return "\n".join(out)


def nonlinear_table(res: dict) -> str:
    """Markdown table of the nonlinear points (``nonlinear.json``): per point and approach,
    tip peak / RMS reduction [%] on the nonlinear model (the ROM's in brackets), the root
    peak reduction, the flap and rate peaks over their limits, the hinge peak and the flap
    left at the end."""
    lines = ["| (f, g) | approach | tip peak red. % NL (ROM) | tip RMS red. % NL (ROM) | "
             "root peak red. % NL | max\\|δ\\|/δ_max | max\\|δ̇\\|/δ̇_max | hinge peak N·m | "
             "\\|δ(end)\\|/δ_max |", "|" + "---|" * 9]
    labels = {k: lab.split(" ", 1)[0] + " " + k for k, lab, *_ in APPROACHES}
    for p in res["points"]:
        for k, *_ in APPROACHES:
            r = p.get(k)
            if r is None:
                continue
            if "failed" in r:
                lines.append(f"| ({p['f']}, {p['g']}) | {labels[k]} | failed: IDAS "
                             f"({r['wall_s']:.0f} s) |" + " |" * 7)
                continue
            lines.append(
                f"| ({p['f']}, {p['g']}) | {labels[k]} | "
                f"{100 * r['tip_peak_reduction']:.1f} ({100 * r['rom']['tip_peak_reduction']:.1f})"
                f" | {100 * r['tip_rms_reduction']:.1f} ({100 * r['rom']['tip_rms_reduction']:.1f})"
                f" | {100 * r['root_peak_reduction']:.1f} | {r['delta_peak'] / p['delta_max']:.3f}"
                f" | {r['rate_peak'] / p['rate_max']:.3f} | {r['hinge_peak']:.4f} | "
                f"{r['delta_final'] / p['delta_max']:.2f} |")
    return "\n".join(lines)


def hinge_table(res: dict) -> str:
    """Markdown table of the hinge-limit designs (``hinge.json``)."""
    ref = res["reference"]
    lines = [f"Unconstrained worst-case hinge peak {ref['hinge_worst']:.4f} N·m (worst-input "
             f"simulation {ref['hinge_worst_input']['simulated_peak']:.4f}), γ "
             f"{ref['gamma']:.4f}.", "",
             "| H_max / worst | H_max [N·m] | γ | worst-case hinge [N·m] (slack) | "
             "worst-input sim. | 1-cos hinge peak [N·m] | tip peak / RMS / root red. % | "
             "design [s] |", "|" + "---|" * 8]
    for p in res["points"]:
        if "gamma" not in p:
            lines.append(f"| {p['fraction']} | {p['hinge_max']:.4f} | failed: "
                         f"{p.get('failed', '')[:80]} |" + " |" * 5)
            continue
        lim = next(r for r in p["limits"] if r["output"] == "hinge_moment")
        lines.append(
            f"| {p['fraction']} | {p['hinge_max']:.4f} | {p['gamma']:.4g} | "
            f"{lim['worst_peak']:.4f} ({100 * lim['slack']:.1f} %) | "
            f"{p['worst_input']['simulated_peak']:.4f} | {p['hinge_peak']:.5f} | "
            f"{100 * p['tip_peak_reduction']:.1f} / {100 * p['tip_rms_reduction']:.1f} / "
            f"{100 * p['root_peak_reduction']:.1f} | {p['design_time_s']:.0f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=HERE / "results")
    ap.add_argument("--table", action="store_true",
                    help="print the grid and the nonlinear points as markdown tables")
    a = ap.parse_args(argv)
    done = []
    if (a.results / "grid.json").exists():
        grid = json.loads((a.results / "grid.json").read_text())
        if a.table:
            print(table(grid))
            print(summary(grid))
        done += [plot_fronts(grid, a.results / "fronts.png"),
                 plot_gamma(grid, a.results / "gamma_cost.png")]
    tabled = a.table and (a.results / "nonlinear.json").exists()
    if tabled:
        print(nonlinear_table(json.loads((a.results / "nonlinear.json").read_text())))
    if (a.results / "hinge.json").exists():
        hinge = json.loads((a.results / "hinge.json").read_text())
        if a.table:
            print(hinge_table(hinge))
        done.append(plot_hinge(hinge, a.results / "hinge.png"))
    if not done and not tabled:
        print(f"no results in {a.results}", file=sys.stderr)
        return 1
    if done:
        print("wrote " + ", ".join(str(p) for p in done))
    return 0


if __name__ == "__main__":
    sys.exit(main())
