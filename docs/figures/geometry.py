"""Draw docs/figures/geometry.png: how sweep, dihedral, taper, chord and left wings are given.

Everything drawn comes from the loader: the embedded ``swept_hale`` wing (right) and its
mirror image (left), their strips' leading and trailing edges, section frames and normals.
Usage: ``python docs/figures/geometry.py`` (overwrites the figure: it is generated).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from casgla.aircraft import model_path, parse_aircraft  # noqa: E402

HERE = Path(__file__).resolve().parent


def _mirror(doc: dict) -> dict:
    beam = doc["beams"][0]
    seg = beam["segments"][0]
    seg["end"] = [seg["end"][0], -seg["end"][1], seg["end"][2]]
    beam["name"] = "left_wing"
    return doc


def _edges(ac):
    """Leading and trailing edge points of every strip (body axes)."""
    el = ac.elements[ac.aero.element]
    mid = 0.5 * (ac.nodes[el[:, 0]] + ac.nodes[el[:, 1]])
    aft = np.einsum("sij,sj->si", ac.frames[ac.aero.element], ac.aero.aft)
    b = 0.5 * ac.aero.chord
    return mid - (b * (1 + ac.aero.a))[:, None] * aft, mid + (b * (1 - ac.aero.a))[:, None] * aft


def main() -> None:
    doc = tomllib.loads(model_path("swept_hale").read_text())
    right = parse_aircraft(doc, elements_scale=0.25)
    left = parse_aircraft(_mirror(tomllib.loads(model_path("swept_hale").read_text())),
                          elements_scale=0.25)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 7.2),
                                   gridspec_kw={"height_ratios": [1.6, 1]})
    for ac, side in ((right, 1), (left, -1)):
        le, te = _edges(ac)
        # planform: y to the right, x (aft) down the page: the free stream flows downwards
        ax1.plot(le[:, 1], le[:, 0], "k-", lw=1.2)
        ax1.plot(te[:, 1], te[:, 0], "k-", lw=1.2)
        ax1.plot(ac.nodes[:, 1], ac.nodes[:, 0], "C0--", lw=1, label="reference line"
                 if side > 0 else None)
        k = ac.aero.n // 2
        ax1.plot([le[k, 1], te[k, 1]], [le[k, 0], te[k, 0]], "C3-", lw=2,
                 label="chord normal to the beam (strip)" if side > 0 else None)
        e = ac.aero.element[k]
        F = ac.frames[e]
        p = 0.5 * (ac.nodes[ac.elements[e, 0]] + ac.nodes[ac.elements[e, 1]])
        for vec, name, col in ((F[:, 0], "e1", "C2"), (F[:, 1], "e2", "C1")):
            ax1.annotate("", xy=(p[1] + 2.2 * vec[1], p[0] + 2.2 * vec[0]), xytext=(p[1], p[0]),
                         arrowprops={"arrowstyle": "->", "color": col, "lw": 1.5})
            ax1.text(p[1] + 2.5 * vec[1], p[0] + 2.5 * vec[0], name, color=col, fontsize=9)
        # a streamwise chord at the same station
        ys = le[k, 1] + 0.0
        chord_s = ac.aero.chord[k] / np.sqrt(1 - F[0, 0] ** 2)
        xs0 = le[k, 0] - 0.0
        ax1.plot([ys, ys], [xs0, xs0 + chord_s], "C4-", lw=2,
                 label="streamwise chord (the format's chord)" if side > 0 else None)
        # front view: y to the right, z up
        ax2.plot(ac.nodes[:, 1], ac.nodes[:, 2], "C0-", lw=1.5)
        tip = ac.tip_node("wing" if side > 0 else "left_wing")
        n = F @ ac.aero.normal[k]
        ax2.annotate("", xy=(p[1] + 2.0 * n[1], p[2] + 2.0 * n[2]), xytext=(p[1], p[2]),
                     arrowprops={"arrowstyle": "->", "color": "C3", "lw": 1.5})
        ax2.text(p[1] + 0.3, p[2] + 1.6, "lift normal n", color="C3", fontsize=8)
        ax2.annotate("", xy=(ac.nodes[tip, 1] + side * 0.1, ac.nodes[tip, 2] + 1.5),
                     xytext=(ac.nodes[tip, 1], ac.nodes[tip, 2]),
                     arrowprops={"arrowstyle": "->", "color": "C2", "lw": 1.5})
        ax2.text(ac.nodes[tip, 1] - (3.6 if side > 0 else -0.3), ac.nodes[tip, 2] + 0.9,
                 "tip up: tip_z > 0,\nroot moment > 0", color="C2", fontsize=8)
    ax1.text(2.5, -0.3, "Λ: sweep back, tip aft", fontsize=9)
    ax1.annotate("free stream (+x)", xy=(-3.0, 4.5), xytext=(-3.0, 1.6), fontsize=9,
                 ha="center", arrowprops={"arrowstyle": "->"})
    ax1.set_xlabel("y [m] (starboard)")
    ax1.set_ylabel("x [m] (aft)")
    ax1.set_aspect("equal")
    ax1.set_ylim(7.5, -1.0)
    ax1.legend(loc="lower center", fontsize=8, ncol=3, frameon=False,
               bbox_to_anchor=(0.5, -0.55))
    ax1.set_title("planform: right wing and its mirror image", fontsize=10)
    ax2.axhline(0.0, color="0.7", lw=0.8)
    ax2.text(4.0, -0.6, "Γ: dihedral, tip up", fontsize=9)
    ax2.text(0.0, -1.4, "tip twist: nose up (about +y on both wings)", ha="center",
             fontsize=8)
    ax2.set_xlabel("y [m]")
    ax2.set_ylabel("z [m] (up)")
    ax2.set_ylim(-1.8, 3.2)
    ax2.set_aspect("equal")
    ax2.set_title("front view (looking aft)", fontsize=10)
    fig.tight_layout()
    fig.savefig(HERE / "geometry.png", dpi=110)


if __name__ == "__main__":
    main()
