"""Plots of the Patil-wing study: reads ``results/`` (written by ``run.py``), writes PNGs.

``python studies/patil_wing/plot.py [--results DIR]`` writes ``vg.png``, ``root_locus.png``,
``flutter_vs_tip.png``, ``tip_load.png`` (with the published points of Patil et al. 2001)
and ``gust.png`` into the results folder. The plot functions take
loaded results (and an axis) and compute nothing but the damping ratio for display.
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
CASES = {"no_drag": "no profile drag", "drag": "with profile-drag preload"}
LABELS = {**CASES, "no_drag_normal": "no profile drag, chord-normal lift",
          "drag_normal": "profile drag, chord-normal lift"}




def plot_vg(vg: dict, info: dict, axes, title: str) -> None:
    """Damping ratio and frequency of the tracked modes vs speed on ``axes`` (2,)."""
    U, lam = vg["speeds"], vg["modes"]
    zeta = -lam.real / np.maximum(np.abs(lam), 1e-12)
    for k in range(lam.shape[1]):
        axes[0].plot(U, zeta[:, k], ".-", ms=3, label=f"mode {k + 1}")
        axes[1].plot(U, lam[:, k].imag, ".-", ms=3)
    for ax in axes:
        for key, style in (("flutter", "r--"), ("divergence", "k:")):
            c = info.get(key)
            if c is not None:
                ax.axvline(c["speed"], color=style[0], ls=style[1:],
                           label=f"{key} {c['speed']:.2f} m/s" if ax is axes[0] else None)
    axes[0].axhline(0.0, color="0.5", lw=0.8)
    # symmetric log: the heavily damped first bending root (zeta ~ 0.8) and the nearly
    # undamped in-plane and torsion modes (zeta ~ 1e-3) on one axis
    axes[0].set_yscale("symlog", linthresh=0.02)
    axes[0].set_ylim(-0.2, 1.0)
    axes[0].set_ylabel(r"damping ratio $\zeta = -\mathrm{Re}\,\lambda/|\lambda|$")
    axes[1].set_ylabel("frequency Im λ [rad/s]")
    axes[1].set_xlabel("speed U [m/s]")
    axes[0].set_title(title)
    axes[0].legend(fontsize=6, ncol=2)


def plot_root_locus(vg: dict, info: dict, ax, title: str) -> None:
    """All eigenvalues (colour: speed) and the tracked modes (lines) in the complex plane."""
    U, eig = vg["speeds"], vg["eigenvalues"]
    uu = np.repeat(U[:, None], eig.shape[1], axis=1)
    ok = np.isfinite(eig)
    sc = ax.scatter(eig[ok].real, eig[ok].imag, c=uu[ok], s=4, cmap="viridis")
    for k in range(vg["modes"].shape[1]):
        ax.plot(vg["modes"][:, k].real, vg["modes"][:, k].imag, "-", lw=0.7, color="0.3")
    c = info.get("flutter")
    if c is not None:
        ax.plot(0.0, c["frequency"], "r*", ms=10, label=f"flutter {c['speed']:.2f} m/s")
    c = info.get("divergence")
    if c is not None:
        ax.plot(0.0, 0.0, "k^", ms=8, label=f"divergence {c['speed']:.2f} m/s")
    ax.legend(fontsize=7, loc="upper left")
    ax.axvline(0.0, color="0.5", lw=0.8)
    ax.set_xlim(-21, 4)
    ax.set_ylim(-2, 130)
    ax.set_xlabel("Re λ [1/s]")
    ax.set_ylabel("Im λ [rad/s]")
    ax.set_title(title)
    plt.colorbar(sc, ax=ax, label="U [m/s]")


def plot_flutter_vs_tip(points: dict[str, dict], axes) -> None:
    """Flutter speed and frequency vs static tip deflection at flutter, on ``axes`` (2,)."""
    for name, p in points.items():
        tip = p["tip"][:, 2]
        axes[0].plot(tip, p["flutter_speed"], "o-", label=LABELS[name])
        axes[1].plot(tip, p["flutter_frequency"], "o-", label=LABELS[name])
        for a, x, y in zip(p["aoa_deg"], tip, p["flutter_speed"], strict=True):
            if name == "drag" and np.isfinite(y):
                axes[0].annotate(f"{a:g}°", (x, y), textcoords="offset points",
                                 xytext=(4, 4), fontsize=7)
    axes[0].set_ylabel("flutter speed [m/s]")
    axes[1].set_ylabel("flutter frequency [rad/s]")
    for ax in axes:
        ax.set_xlabel("static tip vertical displacement at flutter [m]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_title("nonlinear flutter (labels: root AoA)")


def plot_tip_load(points: dict[str, dict], published: dict[str, list], axes) -> None:
    """Flutter speed and frequency vs the tip displacement set by a tip load, with the
    published points (``published["speed" | "frequency"]``: (tip, value) pairs)."""
    for name, p in points.items():
        axes[0].plot(p["tip"][:, 2], p["flutter_speed"], ".-", label=LABELS[name])
        axes[1].plot(p["tip"][:, 2], p["flutter_frequency"], ".-", label=LABELS[name])
    for ax, key in zip(axes, ("speed", "frequency"), strict=True):
        x, y = np.array(published[key]).T
        ax.plot(x, y, "ks", mfc="none", label="Patil et al. 2001 (digitised)")
        ax.set_xlabel("static tip vertical displacement [m]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("flutter speed [m/s]")
    axes[1].set_ylabel("flutter frequency [rad/s]")
    axes[0].set_title("flutter, wing deflected by a tip load (α0 = 0)")


def plot_gust(h: dict, axes, title: str) -> None:
    """Gust velocity, tip displacement increment and root bending moment on ``axes`` (3,)."""
    t = h["t"]
    axes[0].plot(t, h["gust"])
    axes[1].plot(t, h["tip_z_increment"])
    axes[2].plot(t, h["root_moment"])
    axes[0].set_ylabel("gust w_g [m/s]")
    axes[1].set_ylabel("tip Δz [m]")
    axes[2].set_ylabel("root moment [N m]")
    axes[2].set_xlabel("t [s]")
    axes[0].set_title(title)
    for ax in axes:
        ax.grid(alpha=0.3)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--results", type=Path, default=HERE / "results")
    args = ap.parse_args(argv)
    r = load_results(args.results)
    s = r["summary"]
    tag = f"Patil wing, {s['n_elements']} elements, ρ = {s['rho']} kg/m³, α0 = 0"

    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for j, (name, label) in enumerate(CASES.items()):
        plot_vg(r[f"vg_{name}"], s["vg"][name], axes[:, j], f"{label}")
    fig.suptitle(f"V-g: {tag}")
    fig.tight_layout()
    fig.savefig(args.results / "vg.png", dpi=120)

    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    for j, (name, label) in enumerate(CASES.items()):
        plot_root_locus(r[f"vg_{name}"], s["vg"][name], axes[j], label)
    fig.suptitle(f"Root locus: {tag}")
    fig.tight_layout()
    fig.savefig(args.results / "root_locus.png", dpi=120)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    plot_flutter_vs_tip({n: r[f"flutter_vs_tip_{n}"] for n in s["flutter_vs_tip"]}, axes)
    fig.suptitle(f"Flutter about the deformed equilibrium, {s['n_elements']} elements, "
                 f"gravity off")
    fig.tight_layout()
    fig.savefig(args.results / "flutter_vs_tip.png", dpi=120)

    if s.get("tip_load"):
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
        any_cmp = next(iter(s["tip_load"].values()))["published_comparison"]
        published = {k: [(row["tip"], row["published"]) for row in v["rows"]]
                     for k, v in any_cmp.items()}
        plot_tip_load({n: r[f"tip_load_{n}"] for n in s["tip_load"]}, published, axes)
        fig.suptitle(f"Flutter vs tip displacement, {s['n_elements']} elements, gravity off")
        fig.tight_layout()
        fig.savefig(args.results / "tip_load.png", dpi=120)

    c = s["config"]
    fig, axes = plt.subplots(3, 2, figsize=(11, 7), sharex="col")
    plot_gust(r["gust_one_minus_cosine"], axes[:, 0],
              f"1-cos, 2H = {c['gust_length']:g} m, {c['gust_amplitude']:g} m/s")
    plot_gust(r["gust_von_karman"], axes[:, 1],
              f"Von Kármán, L = {c['vk_length']:g} m, σ = {c['vk_sigma']:g} m/s")
    fig.suptitle(f"Nonlinear gust response, U = {c['gust_speed']:g} m/s, "
                 f"α0 = {c['gust_aoa_deg']:g}°, profile drag on")
    fig.tight_layout()
    fig.savefig(args.results / "gust.png", dpi=120)
    print(f"PNGs written to {args.results}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
